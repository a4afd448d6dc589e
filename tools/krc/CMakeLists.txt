# kr210-krc: an emulated KUKA KR C4 with RSI on UDP, for tests, benchmarks and demos.
if(NOT KR210_BUILD_EMULATOR_TOOL)
  return()
endif()
add_executable(kr210-krc main.cpp)
target_link_libraries(kr210-krc PRIVATE kr210::rsi_backend CLI11::CLI11 nlohmann_json::nlohmann_json
                                        Threads::Threads kr210_warnings kr210_sanitizers)
