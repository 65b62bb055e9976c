file(GLOB TERN_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tern ${TERN_TOOL_SOURCES})
target_link_libraries(tern PRIVATE tern::generator tern_firmware_host CLI11::CLI11)
target_compile_options(tern PRIVATE -Wall -Wextra)
