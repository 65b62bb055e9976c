#!/usr/bin/env bash
# The runtime on Cortex-M: cross builds, firmware images under QEMU, measurements.
#
# Usage: tools/embedded.sh [--tern PATH] [--out DIR] [--trials N] [--seed S]
#                          [--lookup nearest|vote] [--formats "packed2 base3 ..."]
#                          [--acrobot ARTIFACT [--acrobot-trials N]] [--host-fma auto|on|off]
#                          [--cores "m4f m0plus"] [--cmake PATH] [--jobs N] [--no-trace]
#                          [--rebuild-policies]
#
#   1. policies   solve the pendulum preset with the host tool; `tern compile` it in every
#                 table format (array form) and, for packed2, the string and incbin forms;
#                 `tern embedded config` writes the plant and trial protocol
#                 (--acrobot: that artifact too, incbin form; tables over 3.5 MiB go to the
#                 AN386's PSRAM and are reported as not fitting its flash); for blocks and runs tables
#                 `tern embedded worst` writes the deepest-path states the bench also measures
#   2. build      embedded/ with cmake/arm-none-eabi.cmake: per core (m4f: mps2-an386,
#                 m0plus: micro:bit-like memory) and policy, the firmware image, the
#                 lookup bench and the runtime-size images
#   3. run        each firmware image under qemu-system-arm (-icount shift=0,sleep=off),
#                 its trials checked against the host firmware_sim (`tern embedded
#                 check`: same success/failure per trial, float differences listed);
#                 each bench image for instructions per lookup and stack;
#                 one bench image per core also under -singlestep -d exec to cross-check
#                 the instruction counts
#   4. results    DIR/results.txt, one record per line ("KIND key=value ..."), printed as
#                 tables at the end; `tern bench` folds them into the bench report
#   5. headers    DIR/measured/policy_NAME.hpp: each table measured on the M4F, compiled again
#                 with `--embedded-results`, so that it states its measured worst case
#
# Exit status: 0 all checks passed; 1 a check failed; 2 bad usage or setup;
# 77 skipped: the cross tools (gcc-arm-none-eabi, libnewlib-arm-none-eabi,
# qemu-system-arm) are not installed (tools/setup.sh installs them).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

tern="$here/build/tools/tern"
out="$here/build/embedded"
trials=20
seed=1
lookup=nearest
formats="packed2 base3 blocks blocks-flat runs"
acrobot=""
acrobot_trials=4
host_fma=auto
cores="m4f m0plus"
cmake_bin="cmake"
jobs=1
do_trace=1
rebuild=0

usage() { sed -n '2,32p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-2}"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --tern) tern="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --trials) trials="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --lookup) lookup="$2"; shift 2 ;;
    --formats) formats="$2"; shift 2 ;;
    --acrobot) acrobot="$2"; shift 2 ;;
    --acrobot-trials) acrobot_trials="$2"; shift 2 ;;
    --host-fma) host_fma="$2"; shift 2 ;;
    --cores) cores="$2"; shift 2 ;;
    --cmake) cmake_bin="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --no-trace) do_trace=0; shift ;;
    --rebuild-policies) rebuild=1; shift ;;
    -h|--help) usage 0 ;;
    *) echo "embedded.sh: unknown argument $1" >&2; usage ;;
  esac
done

# ---- 0. The tools (skip, not fail, when the cross tools are missing) ----
missing=()
for t in arm-none-eabi-gcc arm-none-eabi-g++ arm-none-eabi-size arm-none-eabi-nm qemu-system-arm; do
  command -v "$t" >/dev/null 2>&1 || missing+=("$t")
done
if command -v arm-none-eabi-gcc >/dev/null 2>&1; then
  libm="$(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -print-file-name=libm.a)"
  [ "${libm#/}" != "$libm" ] || missing+=("libm.a (libnewlib-arm-none-eabi)")
fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "SKIPPED: missing ${missing[*]}; install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm (tools/setup.sh)"
  exit 77
fi
if [ ! -x "$tern" ]; then
  echo "embedded.sh: the host tool $tern is missing: build it first (cmake --build build --target tern), or pass --tern" >&2
  exit 2
fi
case "$host_fma" in
  auto) if grep -qw fma /proc/cpuinfo 2>/dev/null && [ "$(uname -m)" = x86_64 ]; then host_fma=ON; else host_fma=OFF; fi ;;
  on|ON) host_fma=ON ;;
  off|OFF) host_fma=OFF ;;
  *) echo "embedded.sh: --host-fma auto|on|off" >&2; exit 2 ;;
esac

pol="$out/policies"
cross="$out/cross"
logs="$out/logs"
mkdir -p "$pol" "$logs"
results="$out/results.txt"
: > "$results.tmp"
failures=()
fail() { echo "FAILED: $*" >&2; failures+=("$*"); }
rec() { echo "$*" >> "$results.tmp"; }

# ---- 1. Policies ----
echo "== policies ($pol)"
"$tern" solve --preset pendulum --threads 1 -q -o "$pol/pendulum.tern"
names=()
declare -A fmt_of   # policy name -> table format
declare -A art_of   # policy name -> artifact
# A header newer than its artifact is reused (--rebuild-policies: never). A stale encoder
# cannot slip through: the generated header static_asserts its format version, and
# `tern embedded check` re-encodes the table and compares checksums with the image's.
fresh() {  # fresh HEADER ARTIFACT
  [ "$rebuild" = 0 ] && [ -f "$1" ] && [ "$1" -nt "$2" ]
}
compile() {  # compile ARTIFACT NAME FORMAT FORM (reuses a fresh header: the acrobot's take minutes)
  local log="$logs/compile_$2.log"
  if fresh "$pol/policy_$2.hpp" "$1" && grep -q "(.*$3, $4 form" "$log" 2>/dev/null; then
    names+=("$2"); fmt_of[$2]="$3"; art_of[$2]="$1"
    sed 's/^/   (reused) /' "$log"
  elif "$tern" compile "$1" -o "$pol/policy_$2.hpp" --name "$2" --format "$3" --table-form "$4" >"$log" 2>&1; then
    names+=("$2"); fmt_of[$2]="$3"; art_of[$2]="$1"
    sed 's/^/   /' "$log"
  else
    echo "   tern compile --format $3 --table-form $4 failed (skipped): $(tail -1 "$log")"
  fi
}
worst() {  # worst ARTIFACT NAME FORMAT [BIN]: the bench's worst-case states (blocks, runs: deepest paths)
  case "$3" in blocks*|runs) ;; *) rm -f "$pol/worst_$2.hpp"; return 0 ;; esac
  "$tern" embedded worst "$1" -o "$pol/worst_$2.hpp" --format "$3" ${4:+--table "$4"} | sed 's/^/   /'
}
for f in $formats; do
  compile "$pol/pendulum.tern" "pendulum_${f//-/_}" "$f" array
  worst "$pol/pendulum.tern" "pendulum_${f//-/_}" "$f"
done
case " $formats " in
  *" packed2 "*)
    compile "$pol/pendulum.tern" pendulum_packed2_string packed2 string
    compile "$pol/pendulum.tern" pendulum_packed2_incbin packed2 incbin ;;
esac
"$tern" embedded config "$pol/pendulum.tern" -o "$pol/image_pendulum.hpp" --trials "$trials" --seed "$seed" \
  --lookup "$lookup"
# The fixed-point path (tern/fixed.hpp): the pendulum's packed2 table read through encoder
# counts (4096 per turn) and Q16 rates; its firmware image (both cores) runs the integer
# lookup and compares it with the float one every step, the host its trials likewise.
declare -A sim_args_of  # policy name -> extra `tern embedded check` options
case " $formats " in
  *" packed2 "*)
    compile "$pol/pendulum.tern" pendfix_packed2 packed2 array
    sim_args_of[pendfix_packed2]="--encoder-counts 4096 --fixed-point 16"  # nearest: the default
    "$tern" embedded config "$pol/pendulum.tern" -o "$pol/image_pendfix.hpp" --trials "$trials" --seed "$seed" \
      ${sim_args_of[pendfix_packed2]} ;;
esac
psram=()
if [ -n "$acrobot" ]; then
  cmp -s "$acrobot" "$pol/acrobot.tern" || cp -f "$acrobot" "$pol/acrobot.tern"
  for f in $formats; do
    n="acrobot_${f//-/_}"
    compile "$pol/acrobot.tern" "$n" "$f" incbin
    bin="$pol/policy_$n.bin"
    [ -f "$bin" ] && worst "$pol/acrobot.tern" "$n" "$f" "$bin"
    if [ -f "$bin" ] && [ "$(stat -c %s "$bin")" -gt $((3584 * 1024)) ]; then
      # Over 3.5 MiB: no room in the AN386's 4 MiB flash beside the image: to PSRAM.
      psram+=("$n")
    fi
  done
  "$tern" embedded config "$pol/acrobot.tern" -o "$pol/image_acrobot.hpp" --trials "$acrobot_trials" \
    --seed "$seed" --lookup "$lookup"
fi

# ---- 2. Build ----
echo "== build ($cross, cores: $cores)"
core_list="${cores// /;}"
name_list="$(IFS=';'; echo "${names[*]}")"
psram_list="$(IFS=';'; echo "${psram[*]}")"
"$cmake_bin" -S "$here/embedded" -B "$cross" -DCMAKE_TOOLCHAIN_FILE="$here/cmake/arm-none-eabi.cmake" \
  -DTERN_POLICY_DIR="$pol" -DTERN_EMBEDDED_POLICIES="$name_list" -DTERN_EMBEDDED_CORES="$core_list" \
  -DTERN_IMAGE_HOST_FMA="$host_fma" -DTERN_PSRAM_POLICIES="$psram_list" > "$logs/configure.log" 2>&1 || { cat "$logs/configure.log"; exit 2; }
if ! "$cmake_bin" --build "$cross" -j "$jobs" > "$logs/build.log" 2>&1; then
  grep -E "error|Error" "$logs/build.log" | head -40
  echo "embedded.sh: the cross build failed (log: $logs/build.log)" >&2
  exit 1
fi

# ---- 3a. Sizes ----
# flash = loaded sections below 0x20000000 (+ .data's image), RAM = 0x20000000..0x20FFFFFF,
# PSRAM = from 0x21000000; debug and attribute sections are not loaded.
sizes() {  # ELF -> "flash ram psram"
  arm-none-eabi-size -A -d "$1" | awk '
    $1 ~ /^\./ && $1 !~ /^\.(debug|comment|ARM\.attributes)/ {
      a = $3 + 0; s = $2 + 0
      if (a < 536870912) flash += s
      else if (a < 553648128) { ram += s; if ($1 == ".data") flash += s }
      else psram += s
    }
    END { printf "%d %d %d\n", flash, ram, psram }'
}
cpu_of() { [ "$1" = m4f ] && echo cortex-m4f || echo cortex-m0plus; }
board_of() { [ "$1" = m4f ] && echo mps2-an386 || echo microbit; }
machine_of() { [ "$1" = m4f ] && echo mps2-an386 || echo microbit; }
# awk (mawk or gawk) has no portable hex conversion: this one.
awk_hex='function hex(s,  i, v) { v = 0; s = tolower(s); for (i = 1; i <= length(s); ++i) v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1; return v }'
stack_size() {  # ELF -> bytes reserved for the stack
  arm-none-eabi-nm "$1" | awk "$awk_hex"'
    $3 == "_sstack" { s = hex($1) } $3 == "_estack" { e = hex($1) } END { print e - s }'
}
heap_symbols() {  # ELF -> names of heap/exception/guard symbols, if any
  arm-none-eabi-nm "$1" | awk '{ print $NF }' |
    grep -E '^(malloc|free|calloc|realloc|_sbrk|_sbrk_r|_malloc_r|_free_r|_Znwj|_Znaj|_ZdlPv|__cxa_throw|__cxa_guard_acquire|__cxa_atexit|atexit)$' || true
}
float_helpers() {  # ELF -> names of libgcc's float/double helpers, if any (soft-float arithmetic)
  arm-none-eabi-nm "$1" | awk '{ print $NF }' |
    grep -E '^__(aeabi_(f|d|[iu]i?2[fd]|[iu]?l2[fd])|[a-z]+[sd]f[0-9]|[a-z]+[sd]f[0-9]?i[0-9])' || true
}
code_of() {  # ELF BASE -> "runtime_code helper_code rodata" of a runtime-size image vs the baseline
  # (readelf; symbols not in the baseline only: FUNC symbols are code, those with "tern"
  # in the name the runtime's, the others library helpers; OBJECT symbols in flash are data).
  local elf="$1" base="$2"
  arm-none-eabi-readelf -sW "$base" | awk '$4 == "FUNC" || $4 == "OBJECT" { print $8 }' | sort -u > "$elf.base_syms"
  arm-none-eabi-readelf -sW "$elf" | awk -v basefile="$elf.base_syms" "$awk_hex"'
    BEGIN { while ((getline l < basefile) > 0) base[l] = 1 }
    ($4 == "FUNC" || $4 == "OBJECT") && !(($8, $2) in done) {
      done[$8, $2] = 1
      name = $8; size = $3 + 0; flash = hex($2) < 536870912 || hex($2) >= 553648128
      if (name in base) next
      if ($4 == "FUNC") {
        if (name ~ /tern/) rt += size
        else helpers += size
      } else if (flash) ro += size
    }
    END { printf "%d %d %d\n", rt, helpers, ro }'
}
su_of() {  # TARGET FUNCTION-REGEX -> static stack bytes of that function (-fstack-usage)
  local su
  su="$(find "$cross/CMakeFiles/$1.dir" -name '*.su' 2>/dev/null | head -1)"
  [ -n "$su" ] && awk -F'\t' -v re="$2" '$1 ~ re { print $2; exit }' "$su" || true
}

echo "== sizes"
for core in $cores; do
  for opt in O2 Os; do
    base="$cross/tern_rt_${core}_base_${opt}.elf"
    for n in "${names[@]}"; do
      for mode in nearest vote both compiled fixed nearest_inlined vote_inlined; do
        elf="$cross/tern_rt_${core}_${n}_${mode}_${opt}.elf"
        [ -f "$elf" ] || continue
        if [ "$mode" = fixed ]; then  # the integer lookup: no float helper may link (beyond the baseline's)
          sf="$(comm -23 <(float_helpers "$elf" | sort) <(float_helpers "$base" | sort) | tr '\n' ' ')"
          [ -z "$sf" ] || fail "$elf (fixed-point lookup) links soft-float helpers: $sf"
        fi
        read -r code helpers ro <<< "$(code_of "$elf" "$base")"
        stack="$(su_of "tern_rt_${core}_${n}_${mode}_${opt}" 'tern_runtime_lookup')"
        rec "runtime cpu=$(cpu_of "$core") policy=$n format=${fmt_of[$n]} mode=$mode opt=-$opt code=$code" \
            "helpers=$helpers rodata=$ro stack=${stack:-?}"
      done
    done
  done
done
for core in $cores; do
  for kind in fw bench; do
    for n in "${names[@]}"; do
      elf="$cross/tern_${kind}_${core}_${n}.elf"
      [ -f "$elf" ] || continue
      read -r i_flash i_ram i_psram <<< "$(sizes "$elf")"
      bad="$(heap_symbols "$elf" | tr '\n' ' ')"
      [ -z "$bad" ] || fail "$elf links $bad"
      rec "image name=tern_${kind}_${core}_${n} cpu=$(cpu_of "$core") format=${fmt_of[$n]} flash=$i_flash ram=$i_ram" \
          "psram=$i_psram stack_reserved=$(stack_size "$elf") heap=0"
    done
  done
done

# An STM32F405's memory map (1 MB flash, 128 KB SRAM; ld/stm32f405.ld): built and size-checked.
for n in "${names[@]}"; do
  elf="$cross/tern_fw_stm32f4_${n}.elf"
  [ -f "$elf" ] || continue
  read -r i_flash i_ram _ <<< "$(sizes "$elf")"
  [ "$i_flash" -le 1048576 ] && [ "$i_ram" -le 131072 ] || fail "$elf does not fit an STM32F405 (flash $i_flash, RAM $i_ram)"
  bad="$(heap_symbols "$elf" | tr '\n' ' ')"
  [ -z "$bad" ] || fail "$elf links $bad"
  rec "image name=tern_fw_stm32f4_${n} cpu=cortex-m4f part=stm32f405 format=${fmt_of[$n]} flash=$i_flash ram=$i_ram" \
      "flash_size=1048576 ram_size=131072 run=no"
  echo "   tern_fw_stm32f4_${n}.elf: flash $i_flash of 1048576 B, RAM $i_ram of 131072 B (STM32F405; built, not run)"
done

# ---- 3b. Firmware images under QEMU, against the host ----
qemu() {  # CORE ELF [extra qemu options...]
  local core="$1" elf="$2"; shift 2
  timeout 1800 qemu-system-arm -M "$(machine_of "$core")" -semihosting-config enable=on,target=native \
    -nographic -monitor none -serial none "$@" -kernel "$elf"
}
echo "== firmware images under QEMU ($trials pendulum trials each, seed $seed, $lookup)"
for core in $cores; do
  for n in "${names[@]}"; do
    elf="$cross/tern_fw_${core}_${n}.elf"
    [ -f "$elf" ] || continue
    log="$logs/fw_${core}_${n}.txt"
    t0=$(date +%s.%N)
    rc=0
    qemu "$core" "$elf" -icount shift=0,sleep=off > "$log" 2>&1 || rc=$?
    secs=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
    summary="$(grep '^@summary' "$log" || true)"
    echo "   $(basename "$elf"): exit $rc in ${secs} s; ${summary#@summary }"
    [ "$rc" -eq 0 ] || { fail "$elf exited with $rc (log $log)"; tail -3 "$log"; continue; }
    peak="$(sed -n 's/.*stack_peak=\([0-9]*\).*/\1/p' <<< "$summary")"
    maxc="$(sed -n 's/.*max_step_counts=\([0-9]*\).*/\1/p' <<< "$summary")"
    hz="$(sed -n 's/.*systick_hz=\([0-9]*\).*/\1/p' <<< "$summary")"
    art="${art_of[$n]}"
    ntrials=$trials; [[ "$n" == acrobot* ]] && ntrials=$acrobot_trials
    chk="$logs/check_${core}_${n}.txt"
    table=(); [ -f "$pol/policy_$n.bin" ] && table=(--table "$pol/policy_$n.bin")
    if [[ "$n" == pendfix* ]]; then  # the fixed-point image: every step against the float lookup
      fx="$(grep '^@fixed' "$log" || true)"
      [ -n "$fx" ] && [[ "$fx" == *" mismatches=0"* ]] || fail "$elf: the fixed-point lookup differs from the float one ($fx)"
      rec "fixed cpu=$(cpu_of "$core") policy=$n ${fx#@fixed }"
      echo "   ${fx#@}"
    fi
    lk="$lookup"; [[ "$n" == pendfix* ]] && lk=nearest  # the fixed-point lookup is a nearest one
    # shellcheck disable=SC2086  # sim_args_of holds several options
    if "$tern" embedded check "$art" "$log" --format "${fmt_of[$n]}" "${table[@]}" --trials "$ntrials" \
         --seed "$seed" --lookup "$lk" ${sim_args_of[$n]:-} > "$chk" 2>&1; then
      line="$(grep '^@result trials' "$chk")"
      rec "trials ${line#@result trials } stack_peak=$peak step_max_instr=$((maxc * 1000000000 / hz)) qemu_s=$secs"
      echo "   $(grep '^outcome' "$chk")"
    else
      cat "$chk"
      fail "$elf: trials differ from the host (see $chk)"
    fi
  done
done

# ---- 3c. Lookup benches ----
echo "== instructions per lookup (QEMU -icount shift=0)"
for core in $cores; do
  traced=0
  for n in "${names[@]}"; do
    elf="$cross/tern_bench_${core}_${n}.elf"
    [ -f "$elf" ] || continue
    log="$logs/bench_${core}_${n}.txt"
    rc=0
    qemu "$core" "$elf" -icount shift=0 > "$log" 2>&1 || rc=$?
    [ "$rc" -eq 0 ] || { fail "$elf exited with $rc (log $log)"; tail -3 "$log"; continue; }
    # The synthetic acrobot table only once per core (every bench image has it).
    grep '^@result ' "$log" | sed 's/^@result //' | while read -r line; do
      if [[ "$line" == *synthetic_acrobot* ]] && [ -n "${seen_synth:-}" ]; then continue; fi
      echo "$line" >> "$results.tmp"
    done
    seen_synth=1
    grep '^@check ' "$log" | sed "s/^@check /   $core $n: /"   # the compiled lookup = the generic one, on the target
    grep '^@result lookup ' "$log" | grep -v synthetic | sed 's/^@result lookup /   /' | cut -c1-150
    # Cross-check against the single-step trace, once per core.
    if [ "$do_trace" = 1 ] && [ "$traced" = 0 ] && [[ "$n" == pendulum* ]]; then
      traced=1
      tlog="$logs/trace_${core}_${n}.log"
      qemu "$core" "$elf" -singlestep -d exec,nochain -D "$tlog" \
        -semihosting-config enable=on,target=native,arg=trace > /dev/null 2>&1 || true
      want="$(for f in lookup:nearest lookup:vote step:nearest; do
                grep "^@first fn=$f policy=$n " "$log" | sed 's/.* instr=//; s/,/ /g'
              done | xargs)"
      got="$(awk '/ tern_mark_begin$/ { w = 1; n = 0; next }
                  / tern_mark_end$/ { if (w) { c[k++] = n; w = 0 } next }
                  w { n++ }
                  END { s = ""; for (f = 1; f < 4; f++) for (i = 0; i < 4; i++) s = s " " (c[f * 4 + i] - c[i] + 1); print s }' "$tlog" | xargs)"
      rm -f "$tlog"
      if [ "$want" = "$got" ]; then
        echo "   single-step trace agrees with the icount counts ($core, $n: $got)"
      else
        fail "instruction counts differ: icount [$want] vs single-step trace [$got] ($core, $n)"
      fi
    fi
  done
done

# ---- 3d. Which tables fit where ----
# Flash a table needs beside the firmware image's code and data: that image's flash
# minus its own (pendulum) table, per core.
reserve() {  # CORE -> bytes of the pendulum packed2 firmware image without its table
  local elf="$cross/tern_fw_${1}_pendulum_packed2.elf" f
  [ -f "$elf" ] || { echo 32768; return; }
  read -r f _ _ <<< "$(sizes "$elf")"
  echo $((f - $(table_bytes pendulum_packed2)))
}
table_bytes() { sed -n 's/^inline constexpr uint32_t kTableBytes = \([0-9]*\)u;.*/\1/p' "$pol/policy_$1.hpp"; }
yn() { [ "$1" -le "$2" ] && echo yes || echo no; }
r4="$(reserve m4f)"; r0="$(reserve m0plus)"
for n in "${names[@]}"; do
  case "$n" in *_string|*_incbin) continue ;; esac
  b="$(table_bytes "$n")"
  rec "fit policy=$n format=${fmt_of[$n]} table=$b an386_flash_4MiB=$(yn $((b + r4)) 4194304)" \
      "an386_psram_16MiB=$(yn "$b" 16777216) stm32f405_flash_1MiB=$(yn $((b + r4)) 1048576)" \
      "m0plus_flash_256KiB=$(yn $((b + r0)) 262144) code_reserve_m4f=$r4 code_reserve_m0plus=$r0"
done

mv -f "$results.tmp" "$results"

# ---- 5. Headers that state their measured worst case ----
# `tern compile --embedded-results`: each table measured on the M4F, compiled again into
# DIR/measured/ with its Cortex-M4F worst case (the records of this very table, matched
# by size and checksum); a table whose records cannot be found fails the run.
echo "== headers with their measured Cortex-M4F worst case ($out/measured)"
mkdir -p "$out/measured"
for n in "${names[@]}"; do
  case "$n" in *_string|*_incbin|pendfix*) continue ;; esac
  grep -q "^lookup .*cpu=cortex-m4f policy=$n " "$results" || continue
  form=array; [ -f "$pol/policy_$n.bin" ] && form=incbin
  mlog="$logs/measured_$n.log"
  if "$tern" compile "${art_of[$n]}" -o "$out/measured/policy_$n.hpp" --name "$n" --format "${fmt_of[$n]}" \
       --table-form "$form" --embedded-results "$results" > "$mlog" 2>&1; then
    echo "   $n: $(sed -n 's|^// tern::lookup<kView> (compiled nearest) takes \(at most [0-9]* instructions\).*|\1|p' \
      "$out/measured/policy_$n.hpp")"
  else
    fail "tern compile --embedded-results for $n: $(tail -1 "$mlog")"
  fi
done

echo "== results: $results"
# One table per record kind, columns from the keys in first-seen order.
awk '
  { kind = $1; if (!(kind in seen)) { seen[kind] = 1; kinds[++nk] = kind }
    r = ++rows[kind]
    for (i = 2; i <= NF; ++i) {
      e = index($i, "="); if (!e) continue
      k = substr($i, 1, e - 1); v = substr($i, e + 1)
      if (!((kind, k) in has)) { has[kind, k] = 1; keys[kind, ++nkeys[kind]] = k; w[kind, k] = length(k) }
      val[kind, r, k] = v; if (length(v) > w[kind, k]) w[kind, k] = length(v)
    } }
  END {
    for (t = 1; t <= nk; ++t) {
      kind = kinds[t]; printf "\n%s\n", kind
      line = " "; for (j = 1; j <= nkeys[kind]; ++j) { k = keys[kind, j]; line = line sprintf(" %-*s", w[kind, k], k) }
      print line
      for (r = 1; r <= rows[kind]; ++r) {
        line = " "
        for (j = 1; j <= nkeys[kind]; ++j) { k = keys[kind, j]; v = ((kind, r, k) in val) ? val[kind, r, k] : "-"; line = line sprintf(" %-*s", w[kind, k], v) }
        print line
      } } }' "$results"
if [ ${#failures[@]} -gt 0 ]; then
  echo
  printf 'FAILED: %s\n' "${failures[@]}"
  exit 1
fi
echo
echo "embedded: all checks passed"
