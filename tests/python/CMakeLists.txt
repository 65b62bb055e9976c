# `import tern` from a staged install (cmake --install into the build tree), never from
# the build tree itself: what a user gets. One fixture installs; each test is one class
# of test_python_module.py, run by the interpreter the module was built for.
# The tests need numpy for the interpreter the module is built for (python3-numpy).
execute_process(COMMAND ${TERN_PYTHON_EXECUTABLE} -c "import numpy" RESULT_VARIABLE tern_no_numpy
                OUTPUT_QUIET ERROR_QUIET)
if(NOT tern_no_numpy EQUAL 0)
  message(STATUS "tern Python tests: skipped (${TERN_PYTHON_EXECUTABLE} has no numpy: apt-get install python3-numpy)")
  return()
endif()

add_executable(tern_lookup_ref ${CMAKE_CURRENT_SOURCE_DIR}/lookup_ref.cpp)
target_link_libraries(tern_lookup_ref PRIVATE tern::generator)

set(stage ${CMAKE_CURRENT_BINARY_DIR}/stage)
add_test(NAME python_staged_install
  COMMAND bash -c "rm -rf '${stage}' && '${CMAKE_COMMAND}' --install '${PROJECT_BINARY_DIR}' --prefix '${stage}' >/dev/null")
set_tests_properties(python_staged_install PROPERTIES FIXTURES_SETUP tern_python_stage)

set(TERN_PYTHON_TESTS
  python_roundtrip_lookups_bit_identical:RoundTrip
  python_bad_spec_raises_with_message:BadInput
  python_sim_equals_tern_sim_json:SimEqualsCli
  python_solve_releases_gil_and_honours_ctrl_c:SolveThreads)
# tern.plot needs matplotlib and Pillow (python3-matplotlib, python3-pil).
execute_process(COMMAND ${TERN_PYTHON_EXECUTABLE} -c "import matplotlib, PIL" RESULT_VARIABLE tern_no_plot
                OUTPUT_QUIET ERROR_QUIET)
if(tern_no_plot EQUAL 0)
  list(APPEND TERN_PYTHON_TESTS python_plot_writes_animated_gif:Plot)
else()
  message(STATUS "tern Python test python_plot_writes_animated_gif: skipped (needs python3-matplotlib python3-pil)")
endif()

foreach(entry ${TERN_PYTHON_TESTS})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 cls)
  add_test(NAME ${name} COMMAND ${TERN_PYTHON_EXECUTABLE} -m unittest -v test_python_module.${cls}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED tern_python_stage
    ENVIRONMENT "PYTHONPATH=${stage}/${TERN_PYTHON_INSTALL_DIR};TERN_STAGE=${stage};TERN_EXE=${stage}/bin/tern;TERN_LOOKUP_REF=$<TARGET_FILE:tern_lookup_ref>;TERN_TEST_WORK=${CMAKE_CURRENT_BINARY_DIR}/work_${cls};TERN_PYTHON=${TERN_PYTHON_EXECUTABLE};PYTHONDONTWRITEBYTECODE=1")
endforeach()

# python3 -m tern.bench runs from the install and prints a rate for every format and mode.
add_test(NAME python_bench_reports_lookups_per_second
  COMMAND ${TERN_PYTHON_EXECUTABLE} -m tern.bench --preset pendulum --coarsen 1 --n 20000 --n-single 2000 --repeat 1)
set_tests_properties(python_bench_reports_lookups_per_second PROPERTIES FIXTURES_REQUIRED tern_python_stage
  ENVIRONMENT "PYTHONPATH=${stage}/${TERN_PYTHON_INSTALL_DIR}"
  PASS_REGULAR_EXPRESSION "blocks +vote +[0-9.]+ M [(] *[0-9.]+ M[)] +[0-9.]+ M")
