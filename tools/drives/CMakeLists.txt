# kr210-drives: six emulated CiA 402 drives on one SocketCAN interface (vcan0), for tests and demos.
if(NOT KR210_BUILD_EMULATOR_TOOL)
  return()
endif()
add_executable(kr210-drives main.cpp)
target_link_libraries(kr210-drives PRIVATE kr210::can_backend kr210::config CLI11::CLI11
                                           Threads::Threads kr210_warnings kr210_sanitizers)
target_compile_definitions(kr210-drives PRIVATE KR210_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
