find_package(doctest REQUIRED)
# One executable per test file: tests/test_<behaviour>.cpp.
add_library(tern_doctest_main STATIC ${CMAKE_CURRENT_SOURCE_DIR}/doctest_main.cpp)
target_link_libraries(tern_doctest_main PUBLIC doctest::doctest)
file(GLOB TERN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TERN_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tern_doctest_main tern::generator tern::sim)
  target_compile_definitions(${name} PRIVATE TERN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              TERN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endforeach()
# Compiled for the generator's CPU, so that it checks the generator's interpolation path.
if(TERN_NATIVE)
  target_compile_options(test_interpolation PRIVATE -march=native)
endif()

# ---- Compiled policies (tern compile): build-time generated headers and header guards ----
# One block, kept together. At build time: solve the pendulum preset and compile it in
# all three table forms into ${TERN_GENERATED_DIR}; test_generated_header_pendulum
# includes those headers (and assembles the incbin .S) and checks them against the
# artifact read at run time. test_generated_header_guards gets the strict-flag object
# of runtime/ (nm) and the compiler (compile-fail test).
set(TERN_GENERATED_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(TERN_PENDULUM_TERN ${TERN_GENERATED_DIR}/pendulum.tern)
add_custom_command(OUTPUT ${TERN_PENDULUM_TERN}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TERN_GENERATED_DIR}
  COMMAND tern solve --preset pendulum --threads 1 -q -o ${TERN_PENDULUM_TERN}
          --log ${TERN_GENERATED_DIR}/pendulum.log.csv
  DEPENDS tern
  COMMENT "tern solve --preset pendulum (for the generated-header test)"
  VERBATIM)
set(TERN_PENDULUM_HEADERS
  ${TERN_GENERATED_DIR}/policy_pendulum.hpp
  ${TERN_GENERATED_DIR}/policy_pendulum_string.hpp
  ${TERN_GENERATED_DIR}/policy_pendulum_incbin.hpp)
add_custom_command(OUTPUT ${TERN_GENERATED_DIR}/policy_pendulum.hpp
  COMMAND tern compile ${TERN_PENDULUM_TERN} -o ${TERN_GENERATED_DIR}/policy_pendulum.hpp --name pendulum
  DEPENDS tern ${TERN_PENDULUM_TERN} VERBATIM)
add_custom_command(OUTPUT ${TERN_GENERATED_DIR}/policy_pendulum_string.hpp
  COMMAND tern compile ${TERN_PENDULUM_TERN} -o ${TERN_GENERATED_DIR}/policy_pendulum_string.hpp
          --name pendulum_string --table-form string
  DEPENDS tern ${TERN_PENDULUM_TERN} VERBATIM)
add_custom_command(
  OUTPUT ${TERN_GENERATED_DIR}/policy_pendulum_incbin.hpp ${TERN_GENERATED_DIR}/policy_pendulum_incbin.S
         ${TERN_GENERATED_DIR}/policy_pendulum_incbin.bin
  COMMAND tern compile ${TERN_PENDULUM_TERN} -o ${TERN_GENERATED_DIR}/policy_pendulum_incbin.hpp
          --name pendulum_incbin --table-form incbin
  DEPENDS tern ${TERN_PENDULUM_TERN} VERBATIM)
foreach(format base3 blocks runs)  # the compressed formats, for test_compiled_lookup_matches_generic
  add_custom_command(OUTPUT ${TERN_GENERATED_DIR}/policy_pendulum_${format}.hpp
    COMMAND tern compile ${TERN_PENDULUM_TERN} -o ${TERN_GENERATED_DIR}/policy_pendulum_${format}.hpp
            --name pendulum_${format} --format ${format}
    DEPENDS tern ${TERN_PENDULUM_TERN} VERBATIM)
  list(APPEND TERN_PENDULUM_HEADERS ${TERN_GENERATED_DIR}/policy_pendulum_${format}.hpp)
endforeach()
add_custom_target(tern_generated_pendulum DEPENDS ${TERN_PENDULUM_HEADERS})
if(TARGET test_compiled_lookup_matches_generic)
  target_include_directories(test_compiled_lookup_matches_generic PRIVATE ${TERN_GENERATED_DIR})
  add_dependencies(test_compiled_lookup_matches_generic tern_generated_pendulum)
endif()
if(TARGET test_generated_header_pendulum)
  enable_language(ASM)
  target_sources(test_generated_header_pendulum PRIVATE ${TERN_GENERATED_DIR}/policy_pendulum_incbin.S)
  set_source_files_properties(${TERN_GENERATED_DIR}/policy_pendulum_incbin.S PROPERTIES
    OBJECT_DEPENDS ${TERN_GENERATED_DIR}/policy_pendulum_incbin.bin)
  target_include_directories(test_generated_header_pendulum PRIVATE ${TERN_GENERATED_DIR})
  add_dependencies(test_generated_header_pendulum tern_generated_pendulum)
  target_compile_definitions(test_generated_header_pendulum PRIVATE
    TERN_GENERATED_DIR="${TERN_GENERATED_DIR}" TERN_TOOL="$<TARGET_FILE:tern>")
endif()
# Strict-flag check: the runtime and generated policy headers (the golden ones in
# tests/golden, all three table storages) must compile warning-free with firmware flags:
# freestanding without C++ standard headers, no exceptions, RTTI or thread-safe statics.
# test_generated_header_guards reads the object with nm (no heap, no throw, no guards,
# no libm). Built with `all`, so a violation breaks every build of the tests.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_library(tern_runtime_strict OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/strict/strict.cpp)
  target_link_libraries(tern_runtime_strict PRIVATE tern::runtime tern::firmware)
  target_include_directories(tern_runtime_strict PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/golden)
  target_compile_options(tern_runtime_strict PRIVATE -ffreestanding -nostdinc++ ${TERN_FIRMWARE_CXX_FLAGS}
    ${TERN_FIRMWARE_WARNINGS} -Wpedantic -Wdouble-promotion -Wcast-align -Wold-style-cast -Wundef)
endif()
if(TARGET test_generated_header_guards AND TARGET tern_runtime_strict)
  add_dependencies(test_generated_header_guards tern_runtime_strict)
  target_compile_definitions(test_generated_header_guards PRIVATE
    TERN_STRICT_OBJECT="$<TARGET_OBJECTS:tern_runtime_strict>"
    TERN_CXX="${CMAKE_CXX_COMPILER}" TERN_NM="${CMAKE_NM}" TERN_OBJDUMP="${CMAKE_OBJDUMP}")
endif()
# ---- end of the compiled-policy block ----

# ---- firmware_sim: closed-loop tests ----
# At build time: solve the pendulum preset and `tern compile` it into
# ${TERN_FWSIM_TEST_DIR}; test_closed_loop_header includes that header and compares
# it with the in-memory path; tern_fw_sim_test_pendulum is the firmware controller
# built against it (embedded flags, -Werror) and test closed_loop_header_vs_tern_sim
# checks that its --csv equals `tern sim --csv` byte for byte; closed_loop_firmware_symbols
# checks (nm) that the firmware objects reference no heap, exceptions, guards or atexit.
set(TERN_FWSIM_TEST_DIR ${CMAKE_CURRENT_BINARY_DIR}/fwsim)
set(TERN_FWSIM_TEST_TERN ${TERN_FWSIM_TEST_DIR}/pendulum.tern)
set(TERN_FWSIM_TEST_HEADER ${TERN_FWSIM_TEST_DIR}/fwsim_pendulum_policy.hpp)
add_custom_command(OUTPUT ${TERN_FWSIM_TEST_TERN}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TERN_FWSIM_TEST_DIR}
  COMMAND tern solve --preset pendulum --threads 1 -q -o ${TERN_FWSIM_TEST_TERN}
  DEPENDS tern
  COMMENT "tern solve --preset pendulum (for the closed-loop header test)"
  VERBATIM)
add_custom_command(OUTPUT ${TERN_FWSIM_TEST_HEADER}
  COMMAND tern compile ${TERN_FWSIM_TEST_TERN} -o ${TERN_FWSIM_TEST_HEADER} --name fwsim_pendulum
  DEPENDS tern ${TERN_FWSIM_TEST_TERN}
  VERBATIM)
add_custom_target(tern_fwsim_test_policy DEPENDS ${TERN_FWSIM_TEST_HEADER})
if(TARGET test_closed_loop_header)
  add_dependencies(test_closed_loop_header tern_fwsim_test_policy)
  target_compile_definitions(test_closed_loop_header PRIVATE
    TERN_FWSIM_POLICY_HEADER="${TERN_FWSIM_TEST_HEADER}" TERN_FWSIM_POLICY_NS=tern_policy_fwsim_pendulum
    TERN_FWSIM_ARTIFACT="${TERN_FWSIM_TEST_TERN}")
endif()
tern_add_firmware_sim(tern_fw_sim_test_pendulum HEADER ${TERN_FWSIM_TEST_HEADER} NAME fwsim_pendulum
                      DEPENDS tern_fwsim_test_policy)
add_test(NAME closed_loop_header_vs_tern_sim
  COMMAND ${CMAKE_COMMAND} -DTERN=$<TARGET_FILE:tern> -DFWSIM=$<TARGET_FILE:tern_fw_sim_test_pendulum>
          -DARTIFACT=${TERN_FWSIM_TEST_TERN} -DOUT=${TERN_FWSIM_TEST_DIR}/compare
          "-DARGS=--trials;200;--seed;5;--rate;50;--lookup;vote;--noise-angle;0.5;--noise-velocity;2;--delay-ticks;1"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_sim.cmake)
add_test(NAME closed_loop_firmware_symbols
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DOBJECTS=$<TARGET_OBJECTS:tern_fw_sim_test_pendulum_firmware>"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)
# ---- end of the firmware_sim block ----

# The fixed-point lookup in the closed loop: `tern sim --fixed-point` commands through
# tern::fixed::lookup and compares it with the float lookup of the state's float twin at
# every control step; it exits non-zero on a single difference. A power-of-two encoder with
# Q16 rates, and 3,600 counts per turn (counts on cell edges) with Q8, with noise.
add_test(NAME sim_fixed_point_equals_float
  COMMAND sh -c "$<TARGET_FILE:tern> sim ${TERN_PENDULUM_TERN} --trials 100 --encoder-counts 4096 --fixed-point 16 -q && \
                 $<TARGET_FILE:tern> sim ${TERN_PENDULUM_TERN} --trials 100 --encoder-counts 3600 --fixed-point 8 \
                   --noise-angle 1 --noise-velocity 5 --rate 50 -q")

# tools/bench/hold_bench: times the pendulum's holds and prints the figure; refuses a call
# without a problem, or with an unknown preset (exit 2), with a message.
add_test(NAME hold_bench_times_holds_and_refuses_bad_input
  COMMAND sh -c "$<TARGET_FILE:hold_bench> --preset pendulum --every 1 --repetitions 2 | \
                   grep -E '^pendulum: [0-9.]+ us per 16-node hold \\(fastest of 2\\), 243 holds' && \
                 ! $<TARGET_FILE:hold_bench> 2> /dev/null && \
                 $<TARGET_FILE:hold_bench> --preset nope 2>&1 | grep -q \"unknown preset 'nope'\"")

# ---- solver robustness ----
add_test(NAME solve_killed_and_resumed_is_byte_identical
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh $<TARGET_FILE:tern> ${CMAKE_CURRENT_BINARY_DIR}/kill_resume)
# Distributed solves (docs/DISTRIBUTED.md): only when tern was built with MPI and mpiexec
# exists. tests/distributed_solve.sh runs the ranks oversubscribed, as root if need be.
if(TARGET tern_generator_mpi AND MPIEXEC_EXECUTABLE)
  foreach(case identical-dense identical-stochastic identical-held kill-resume memory-plan error-once)
    add_test(NAME distributed_solve_${case}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/distributed_solve.sh $<TARGET_FILE:tern> ${MPIEXEC_EXECUTABLE}
              ${CMAKE_CURRENT_BINARY_DIR}/distributed_${case} ${case})
    # Open MPI's runtime leaves its own allocations behind at MPI_Finalize, which
    # LeakSanitizer reports from every rank; tern's leaks are checked by every other test.
    if(TERN_SANITIZE)
      set_tests_properties(distributed_solve_${case} PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
    endif()
  endforeach()
endif()
add_test(NAME fuzz_spec_artifact_lookup_briefly
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/fuzz.sh 15 ${PROJECT_BINARY_DIR}/fuzz)
set_tests_properties(fuzz_spec_artifact_lookup_briefly PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
add_test(NAME install_find_package_and_tern_add_policy
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_and_use.sh ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/install_and_use host)
add_test(NAME install_and_cross_build_example_for_cortex_m
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_and_use.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/install_and_use_cortex_m cortex-m)
set_tests_properties(install_and_cross_build_example_for_cortex_m PROPERTIES SKIP_RETURN_CODE 77)

# ---- tern bench ----
# test_bench_report formats a fixed bench report, parses the tools' outputs, and runs a
# quick bench of the pendulum through tern_bench with the real tern binary and lookup
# executables (no time is asserted).
if(TARGET test_bench_report AND TARGET tern_bench)
  target_link_libraries(test_bench_report PRIVATE tern_bench)
  add_dependencies(test_bench_report tern lookup_count)
  set(TERN_BENCH_TEST_DEFS TERN_BENCH_TEST_TERN="$<TARGET_FILE:tern>"
                           TERN_BENCH_TEST_LOOKUP_COUNT="$<TARGET_FILE:lookup_count>")
  if(TARGET lookup_bench)
    add_dependencies(test_bench_report lookup_bench)
    list(APPEND TERN_BENCH_TEST_DEFS TERN_BENCH_TEST_LOOKUP_BENCH="$<TARGET_FILE:lookup_bench>")
  endif()
  target_compile_definitions(test_bench_report PRIVATE ${TERN_BENCH_TEST_DEFS})
  set_tests_properties(test_bench_report PROPERTIES TIMEOUT 300)
endif()
# ---- end of the tern bench block ----

# ---- compressed table formats ----
# test_compressed_formats compiles the headers it generates in every format with the
# compiler (firmware flags, -fsyntax-only): their static_asserts must hold.
if(TARGET test_compressed_formats)
  target_compile_definitions(test_compressed_formats PRIVATE TERN_CXX="${CMAKE_CXX_COMPILER}"
    TERN_FIRMWARE_FLAGS="${TERN_FIRMWARE_CXX_FLAGS_TEXT} ${TERN_FIRMWARE_WARNINGS_TEXT}")
endif()
# ---- end of the compressed-formats block ----

# ---- embedded: Cortex-M builds and firmware images under QEMU ----
# tools/embedded.sh cross-compiles embedded/ with cmake/arm-none-eabi.cmake (its own
# CMake project in ${PROJECT_BINARY_DIR}/embedded/cross), runs the firmware images
# (pendulum, every table format, Cortex-M4F on mps2-an386 and Cortex-M0+ code on
# microbit) under qemu-system-arm, checks every trial's outcome against the host
# firmware_sim (tern embedded check), and measures sizes and instructions per lookup
# (results.txt there, which `tern bench` reads). Exit 77 when the cross tools are not
# installed: reported as skipped, not passed (tools/setup.sh installs them).
add_test(NAME embedded_qemu
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/embedded.sh --tern $<TARGET_FILE:tern> --cmake ${CMAKE_COMMAND}
          --out ${PROJECT_BINARY_DIR}/embedded)
set_tests_properties(embedded_qemu PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800 LABELS "embedded;slow")
# ---- end of the embedded block ----

# ---- plant libraries: a user's plant from the installed package; bad libraries refused ----
# custom_plant_from_install.sh installs tern, builds examples/custom_plant against the
# staged install (tern_add_plant, tern_add_policy PLANTS), runs its closed loop, and
# drives `tern --plants` by hand (solve, sim, inspect, compile); cortex-m also runs the
# controller on the Cortex-M4F under QEMU against the host's output (77: no cross tools).
add_test(NAME custom_plant_from_install
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/custom_plant_from_install.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/custom_plant host)
add_test(NAME custom_plant_from_install_cortex_m
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/custom_plant_from_install.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/custom_plant_cortex_m cortex-m)
set_tests_properties(custom_plant_from_install custom_plant_from_install_cortex_m PROPERTIES TIMEOUT 300)
set_tests_properties(custom_plant_from_install_cortex_m PROPERTIES SKIP_RETURN_CODE 77)
# plant_library_refused.sh: each bad library (tests/plant_libraries/) is refused with
# a message naming the file and the piece; the incomplete declarations are built the
# way a user's are (tern_add_plant).
add_library(tern_test_plant_no_entry MODULE ${CMAKE_CURRENT_SOURCE_DIR}/plant_libraries/no_entry.cpp)
add_library(tern_test_plant_wrong_abi MODULE ${CMAKE_CURRENT_SOURCE_DIR}/plant_libraries/wrong_abi.cpp)
target_link_libraries(tern_test_plant_wrong_abi PRIVATE tern::plant_sdk)
tern_add_plant(tern_test_plant_no_name HEADER ${CMAKE_CURRENT_SOURCE_DIR}/plant_libraries/no_name.hpp MODEL NoName)
tern_add_plant(tern_test_plant_axis_mismatch HEADER ${CMAKE_CURRENT_SOURCE_DIR}/plant_libraries/axis_mismatch.hpp
               MODEL AxisMismatch)
tern_add_plant(tern_test_plant_false_symmetry HEADER ${CMAKE_CURRENT_SOURCE_DIR}/plant_libraries/false_symmetry.hpp
               MODEL FalseSymmetry)
add_custom_target(tern_test_plant_libraries ALL DEPENDS tern_test_plant_no_entry tern_test_plant_wrong_abi
                  tern_test_plant_no_name tern_test_plant_axis_mismatch tern_test_plant_false_symmetry)
add_test(NAME plant_library_refused
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/plant_library_refused.sh $<TARGET_FILE:tern>
          ${CMAKE_CURRENT_BINARY_DIR}/plant_library_refused $<TARGET_FILE:tern_test_plant_no_entry>
          $<TARGET_FILE:tern_test_plant_wrong_abi> $<TARGET_FILE:tern_test_plant_no_name>
          $<TARGET_FILE:tern_test_plant_axis_mismatch> $<TARGET_FILE:tern_test_plant_false_symmetry>)
# ---- end of the plant-library block ----

# tern sim --sweep against separate --param-scale runs (issue #16's sweep mode).
add_test(NAME sim_sweep_matches_separate_runs
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim_sweep_matches_separate_runs.sh $<TARGET_FILE:tern>
          ${CMAKE_CURRENT_BINARY_DIR}/sim_sweep)

# The Python module (issue #21), tested from a staged install: tests/python/.
if(TARGET tern_python_module)
  add_subdirectory(python)
endif()

# tools/tradeoff.py (issue #20's bytes against time-to-goal curve): its margin reaches the table.
add_test(NAME tradeoff_margin_reaches_the_table
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tradeoff_margin_reaches_the_table.sh $<TARGET_FILE:tern>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/tradeoff)
set_tests_properties(tradeoff_margin_reaches_the_table PROPERTIES SKIP_RETURN_CODE 77)

# tools/bank.py (issue #16's bank of policies, one per model): each model solved, the bank runs.
add_test(NAME bank_tool_solves_each_model
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bank_tool_solves_each_model.sh $<TARGET_FILE:tern>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/bank)
set_tests_properties(bank_tool_solves_each_model PROPERTIES SKIP_RETURN_CODE 77)
