# The plant models' equations of motion: freestanding headers shared by the generator,
# the host simulator and the firmware images.
add_library(tern_plants INTERFACE)
add_library(tern::plants ALIAS tern_plants)
target_include_directories(tern_plants INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/plants/include>)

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
if(TERN_NATIVE)
  target_compile_options(tern_generator PRIVATE -march=native)
endif()
target_compile_definitions(tern_generator PUBLIC TERN_VERSION="${PROJECT_VERSION}")
