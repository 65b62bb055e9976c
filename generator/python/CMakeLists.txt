# The Python module: `import tern` (generator/python/tern/, the package; tern_module.cpp,
# its C++ core tern._tern), linked with the libraries the `tern` tool uses. Installed
# under <prefix>/TERN_PYTHON_INSTALL_DIR (the interpreter's platlib, e.g.
# lib/python3.11/dist-packages): on sys.path for Debian's /usr/local and /usr; for any
# other prefix, PYTHONPATH=<prefix>/TERN_PYTHON_INSTALL_DIR.
#
# Debian's interpreter by default: its numpy, matplotlib and Pillow are what the
# package uses (a pyenv `python3` on PATH usually lacks them).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.7 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "tern Python module: OFF, its tests skipped (needs Python 3 headers and pybind11: apt-get install pybind11-dev "
                 "python3-pybind11 python3-dev, or configure with -DTERN_PYTHON=OFF to silence this)")
  return()
endif()
message(STATUS "tern Python module: ON (${Python_EXECUTABLE}, pybind11 ${pybind11_VERSION})")
set(TERN_PYTHON_EXECUTABLE "${Python_EXECUTABLE}" CACHE INTERNAL "the interpreter the module is built for")
# The interpreter's own platlib relative to its prefix (Debian: lib/python3.11/dist-packages,
# on sys.path for the prefixes /usr/local and /usr; a venv: lib/python3.11/site-packages).
execute_process(COMMAND ${Python_EXECUTABLE} -c
                  "import os, sysconfig; p = sysconfig.get_paths(); print(os.path.relpath(p['platlib'], p['data']))"
                OUTPUT_VARIABLE tern_python_platlib OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR tern_python_platlib STREQUAL "")
  set(tern_python_platlib "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages")
endif()
set(TERN_PYTHON_INSTALL_DIR "${tern_python_platlib}" CACHE STRING
    "Where the tern Python package is installed, relative to the prefix")

# A shared module links the generator and the simulator: they must be position-independent.
set_target_properties(tern_generator tern_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)

pybind11_add_module(tern_python_module MODULE tern_module.cpp)
set_target_properties(tern_python_module PROPERTIES OUTPUT_NAME _tern
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tern)
target_link_libraries(tern_python_module PRIVATE tern::generator tern::sim CLI11::CLI11)
target_compile_options(tern_python_module PRIVATE -Wall -Wextra)
if(TERN_NATIVE)
  target_compile_options(tern_python_module PRIVATE -march=native)  # the vectorised lookups
endif()

# The pure-Python part, copied beside the module so the build tree is importable too
# (PYTHONPATH=build/generator/python).
file(GLOB TERN_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tern/*.py)
foreach(f ${TERN_PYTHON_SOURCES})
  get_filename_component(n ${f} NAME)
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/tern/${n} COPYONLY)
endforeach()
install(TARGETS tern_python_module LIBRARY DESTINATION ${TERN_PYTHON_INSTALL_DIR}/tern)
install(FILES ${TERN_PYTHON_SOURCES} DESTINATION ${TERN_PYTHON_INSTALL_DIR}/tern)
