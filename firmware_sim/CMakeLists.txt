# Host side of the software-in-the-loop simulation (plant, sensors, Monte Carlo).
file(GLOB TERN_FWSIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/*.cpp)
add_library(tern_firmware_host STATIC ${TERN_FWSIM_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/host/empty.cpp)
target_include_directories(tern_firmware_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tern_firmware_host PUBLIC tern::generator tern::runtime)
