#!/usr/bin/python3
"""The compression trade-off: table bytes against time to goal, per admissible margin.

    /usr/bin/python3 tools/tradeoff.py [--tern build/tools/tern] [--out out/tradeoff]
        [--preset acrobot --margins holds:0+shell:1,holds:0.5+nocare,delta:100+nocare ...] [--trials 400]

For every preset and margin ("holds:M" sets [solver] admissible_holds = M, "delta:D"
admissible_delta = D; then "+nocare" drops the preset's [care] section, "+shell:M",
"+dilation:D", "+trials:N" set its keys) it writes the preset's spec with that margin, solves it (`tern
solve`; an artifact already there for the same spec text is reused, and so is a sim run
already made with the same command on it), and runs `tern sim
--format F` (the bytes `tern compile --format F` writes), nearest lookup, at the policy's
rate and at 50 Hz, for packed2 (the policy itself, once per preset) and for the
compressed formats. Results: OUT/tradeoff.csv (one row per preset, margin, format,
rate), OUT/tradeoff.md (Markdown tables, ratios to packed2's times); the figure is
`tools/plot.py tradeoff OUT/tradeoff.csv -o PNG`.
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys

DEFAULT_MARGINS = {
    "pendulum": "delta:20,holds:0.5,holds:1,holds:2",
    "acrobot-small": "delta:10,holds:0.25,holds:0.5,holds:1",
    "acrobot": "holds:0,holds:0+shell:2,holds:0.5,holds:0+dilation:2,holds:0.5+shell:3,holds:0.25+shell:3,holds:0.4+shell:3,"
               "holds:0+dilation:0,delta:100+nocare,holds:0.25+nocare,holds:0.5+nocare,holds:1+nocare",
}
FIELDS = ["preset", "margin", "format", "data_bytes", "rate_hz", "successes", "trials", "t_goal_median_s",
          "t_goal_p90_s", "care"]


def care_of(spec_text):
    """The spec's [care] settings in one line ("" without a care region)."""
    m = re.search(r"\n\[care\][^\n]*\n((?:[a-z_]+ = [^\n]*\n?)*)", spec_text)
    if not m:
        return ""
    keys = dict(re.findall(r"^([a-z_]+) = ([^#\n]*?)\s*(?:#.*)?$", m.group(1), flags=re.M))
    return " ".join(f"{k}={keys[k]}" for k in ("trials", "rates", "dilation", "shell_holds") if k in keys)


def spec_with_margin(tern, preset, margin):
    """The preset's spec with the margin "KIND:V", then "+"-joined care settings:
    "+nocare" drops the [care] section, "+shell:M", "+dilation:D", "+trials:N" set its keys
    (e.g. "holds:0+shell:1")."""
    first, *mods = margin.split("+")
    kind, _, value = first.partition(":")
    if kind not in ("holds", "delta") or not value:
        raise SystemExit(f"tradeoff: margin {margin!r}: write holds:M or delta:D, then +nocare, +shell:M, ...")
    text = subprocess.run([tern, "spec", "show", preset], check=True, capture_output=True, text=True).stdout
    key = "admissible_holds" if kind == "holds" else "admissible_delta"
    line = f"{key} = {float(value)!r}"
    text, n = re.subn(r"^admissible_(delta|holds) = [^\n]*", line, text, count=1, flags=re.M)
    if n != 1:
        raise SystemExit(f"tradeoff: no admissible margin line in `tern spec show {preset}`")
    care_keys = {"shell": "shell_holds", "dilation": "dilation", "trials": "trials"}
    for mod in mods:
        name, _, v = mod.partition(":")
        if name == "nocare":
            text = re.sub(r"\n\[care\].*?(?=\n\[|\Z)", "", text, flags=re.S).rstrip("\n") + "\n"
        elif name in care_keys and v:
            if "\n[care]" not in text:
                raise SystemExit(f"tradeoff: {mod!r}: `tern spec show {preset}` has no [care] section")
            k = care_keys[name]
            val = repr(float(v)) if k == "shell_holds" else str(int(v))
            text, n = re.subn(rf"^{k} = [^\n]*", f"{k} = {val}", text, count=1, flags=re.M)
            if n == 0:
                text = text.rstrip("\n") + f"\n{k} = {val}\n"
            if k == "dilation" and int(v) == 0:  # no shell: no margin for it
                text = re.sub(r"^shell_holds = [^\n]*\n?", "", text, flags=re.M)
        else:
            raise SystemExit(f"tradeoff: margin {margin!r}: unknown setting {mod!r} (nocare, shell:M, dilation:D, trials:N)")
    return text


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode not in (0, 1):  # 1: ran, but --require-success or not converged
        raise SystemExit(f"tradeoff: `{' '.join(cmd)}` failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    return r


def solve(tern, spec_text, base):
    toml, art = base + ".toml", base + ".tern"
    if not (os.path.exists(art) and os.path.exists(toml) and open(toml).read() == spec_text):
        with open(toml, "w") as f:
            f.write(spec_text)
        run([tern, "solve", "--spec", toml, "-o", art, "-q", "--checkpoint-every", "0"])
    return art


def sim(tern, art, fmt, rate, trials, out_json):
    cmd = [tern, "sim", art, "--format", fmt, "--trials", str(trials), "--json", out_json]
    if rate:
        cmd += ["--rate", str(rate)]
    out_txt = out_json[:-len(".json")] + ".txt"
    # A run already made for this artifact and command is reused (an interrupted curve resumes).
    if (os.path.exists(out_txt) and os.path.exists(out_json) and os.path.getmtime(out_json) >= os.path.getmtime(art)
            and open(out_txt).readline().rstrip("\n") == " ".join(cmd)):
        stdout = open(out_txt).read()
    else:
        stdout = run(cmd).stdout
        with open(out_txt, "w") as f:
            f.write(" ".join(cmd) + "\n" + stdout)
    m = re.search(r"table: .*?, (\d+) bytes", stdout)
    if not m:
        raise SystemExit(f"tradeoff: no table size in the output of `{' '.join(cmd)}`")
    j = json.load(open(out_json))
    return int(m.group(1)), j


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tern", default="build/tools/tern")
    p.add_argument("--out", default="out/tradeoff")
    p.add_argument("--preset", action="append", help="preset (repeat; default pendulum, acrobot-small, acrobot)")
    p.add_argument("--margins", action="append",
                   help="comma-separated margins for the preset given just before (holds:M, delta:D)")
    p.add_argument("--formats", default="blocks", help="compressed formats, comma-separated (default blocks)")
    p.add_argument("--trials", type=int, default=400)
    p.add_argument("--rates", default="policy,50", help="control rates: 'policy' (1/dt) and/or Hz (default policy,50)")
    a = p.parse_args()
    presets = a.preset or list(DEFAULT_MARGINS)
    margins = a.margins or []
    if margins and len(margins) != len(presets):
        raise SystemExit("tradeoff: give --margins once per --preset, or not at all")
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for i, preset in enumerate(presets):
        ms = (margins[i] if margins else DEFAULT_MARGINS.get(preset, "delta:1")).split(",")
        done_packed2 = False
        for margin in ms:
            tag = margin.replace(":", "")
            base = os.path.join(a.out, f"{preset}.{tag}")
            print(f"{preset} {margin}: solve", file=sys.stderr, flush=True)
            text = spec_with_margin(a.tern, preset, margin)
            art = solve(a.tern, text, base)
            formats = ([] if done_packed2 else ["packed2"]) + a.formats.split(",")
            done_packed2 = True
            for fmt in formats:
                for rate in a.rates.split(","):
                    hz = None if rate == "policy" else float(rate)
                    print(f"  {fmt} at {rate} Hz", file=sys.stderr, flush=True)
                    size, j = sim(a.tern, art, fmt, hz, a.trials, f"{base}.{fmt}.{rate}.json")
                    rows.append({"preset": preset, "margin": "—" if fmt == "packed2" else margin, "format": fmt,
                                 "data_bytes": size, "rate_hz": j["settings"]["rate_hz"],
                                 "successes": j["successes"], "trials": j["trials"],
                                 "t_goal_median_s": j["t_goal_median_s"], "t_goal_p90_s": j["t_goal_p90_s"],
                                 "care": "" if fmt == "packed2" else care_of(text)})
    with open(os.path.join(a.out, "tradeoff.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    md = []
    for preset in presets:
        md.append(f"\n{preset}:\n")
        md.append("| margin | care region | format | data B | rate | success | time to goal, median / p90 | vs packed2 |")
        md.append("|---|---|---|---:|---:|---:|---|---|")
        ref = {r["rate_hz"]: r for r in rows if r["preset"] == preset and r["format"] == "packed2"}
        for r in (r for r in rows if r["preset"] == preset):
            b = ref.get(r["rate_hz"])
            t = (f"{r['t_goal_median_s']:.2f} / {r['t_goal_p90_s']:.2f} s" if r["successes"] else "–")
            vs = (f"{r['t_goal_median_s'] / b['t_goal_median_s']:.3f}x / {r['t_goal_p90_s'] / b['t_goal_p90_s']:.3f}x"
                  if b and r["successes"] and b["successes"] else "–")
            md.append(f"| {r['margin']} | {r['care'] or '—'} | {r['format']} | {r['data_bytes']:,} | {r['rate_hz']:g} Hz | "
                      f"{r['successes']}/{r['trials']} | {t} | {vs} |")
    with open(os.path.join(a.out, "tradeoff.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
