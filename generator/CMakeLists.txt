# The plant models' equations of motion: freestanding headers shared by the generator,
# the host simulator and the firmware images.
add_library(tern_plants INTERFACE)
add_library(tern::plants ALIAS tern_plants)
target_include_directories(tern_plants INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/plants/include>
                                                $<INSTALL_INTERFACE:include>)
target_compile_features(tern_plants INTERFACE cxx_std_17)

# What a plant library (tern_add_plant(), cmake/TernPlant.cmake) compiles against: the
# plant headers, the runtime, and the header-only part of the generator that turns a
# model into a registry entry with its vectorised hold (tern/gen/plant_model.hpp,
# plant_library.hpp and what they include). A plant library links nothing of tern's.
add_library(tern_plant_sdk INTERFACE)
add_library(tern::plant_sdk ALIAS tern_plant_sdk)
target_include_directories(tern_plant_sdk INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                    $<INSTALL_INTERFACE:include>)
target_link_libraries(tern_plant_sdk INTERFACE tern_plants tern_runtime)
set(TERN_PLANT_SDK_HEADERS plant.hpp plant_model.hpp plant_library.hpp spec.hpp fastmath.hpp rk_tableaux.hpp)
list(TRANSFORM TERN_PLANT_SDK_HEADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/include/tern/gen/)
set(TERN_PLANT_SDK_HEADERS ${TERN_PLANT_SDK_HEADERS} PARENT_SCOPE)

file(GLOB TERN_GENERATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tern_generator STATIC ${TERN_GENERATOR_SOURCES})
add_library(tern::generator ALIAS tern_generator)
target_include_directories(tern_generator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tern_generator
  PUBLIC tern::runtime tern::plants
  PRIVATE Eigen3::Eigen tomlplusplus::tomlplusplus OpenMP::OpenMP_CXX Threads::Threads ${CMAKE_DL_LIBS})
if(TARGET zstd::libzstd_shared)
  target_link_libraries(tern_generator PRIVATE zstd::libzstd_shared)
else()
  target_link_libraries(tern_generator PRIVATE zstd::libzstd_static)
endif()
target_compile_options(tern_generator PRIVATE -Wall -Wextra)
# The plants' lanes (tern/gen/plant_model.hpp): GCC turns a model's `a & b` of float
# comparisons into branches and, while a comparison may trap, will not make them selects
# again, which leaves the lane loops of the goal test scalar. The flag changes no arithmetic,
# and tern reads no floating-point exception flags (docs/SOLVER.md, "The end-of-sub-step tests").
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/plants.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
if(TERN_NATIVE)
  target_compile_options(tern_generator PRIVATE -march=native)
endif()
target_compile_definitions(tern_generator PUBLIC TERN_VERSION="${PROJECT_VERSION}")

# Distributed solves (docs/DISTRIBUTED.md): the MPI Exchange, in a library of its own
# that only the tern tool links, so that tern builds and solves single-process without MPI.
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  add_library(tern_generator_mpi STATIC ${CMAKE_CURRENT_SOURCE_DIR}/mpi/exchange_mpi.cpp)
  target_link_libraries(tern_generator_mpi PUBLIC tern_generator MPI::MPI_CXX)
  target_compile_definitions(tern_generator_mpi PUBLIC TERN_HAVE_MPI=1)
  target_compile_options(tern_generator_mpi PRIVATE -Wall -Wextra)
  message(STATUS "tern: MPI found (${MPI_CXX_LIBRARIES}): tern solve runs distributed under mpirun/srun")
else()
  message(STATUS "tern: MPI not found: tern solve runs single-process only")
endif()
