# ctest helper: runs `tern sim ARTIFACT ARGS --csv A` and the header-built firmware
# simulator `FWSIM ARTIFACT ARGS --csv B`, and fails unless A and B are identical.
#   cmake -DTERN=... -DFWSIM=... -DARTIFACT=... -DOUT=dir "-DARGS=--trials;50" -P compare_sim.cmake
foreach(v TERN FWSIM ARTIFACT OUT)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "compare_sim.cmake: -D${v}=... missing")
  endif()
endforeach()
file(MAKE_DIRECTORY "${OUT}")
execute_process(COMMAND "${TERN}" sim "${ARTIFACT}" ${ARGS} --csv "${OUT}/memory.csv" -q
                RESULT_VARIABLE rc_mem OUTPUT_VARIABLE out_mem ERROR_VARIABLE err_mem)
execute_process(COMMAND "${FWSIM}" "${ARTIFACT}" ${ARGS} --csv "${OUT}/header.csv"
                RESULT_VARIABLE rc_fw OUTPUT_VARIABLE out_fw ERROR_VARIABLE err_fw)
message("tern sim (in-memory table):\n${out_mem}${err_mem}")
message("firmware built against the generated header:\n${out_fw}${err_fw}")
if(NOT rc_mem EQUAL 0 OR NOT rc_fw EQUAL 0)
  message(FATAL_ERROR "a simulator failed (tern sim: ${rc_mem}, header build: ${rc_fw})")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -E compare_files "${OUT}/memory.csv" "${OUT}/header.csv"
                RESULT_VARIABLE differ)
if(differ)
  message(FATAL_ERROR "per-trial results differ: ${OUT}/memory.csv vs ${OUT}/header.csv")
endif()
file(STRINGS "${OUT}/memory.csv" rows)
list(LENGTH rows n)
math(EXPR n "${n} - 1")
message("identical per-trial results (${n} trials): ${OUT}/memory.csv == ${OUT}/header.csv")
