# libFuzzer targets over the sans-I/O CANopen code (sources in fuzz/). Built only with
# -DKR210_BUILD_FUZZERS=ON and clang (the `fuzz` preset); run them with tools/fuzz.
if(NOT KR210_BUILD_FUZZERS)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "KR210_BUILD_FUZZERS needs clang++ (libFuzzer): use the `fuzz` preset")
endif()

set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
               -fno-omit-frame-pointer -g -O1)

# The protocol sources, compiled with coverage instrumentation (the module library is not).
add_library(kr210_fuzz_canopen STATIC
  ${PROJECT_SOURCE_DIR}/can_backend/src/canopen.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/cia402.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/od.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/sdo.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/error_names.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/drive_emulator.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/emulator_cia402.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/emulator_sdo.cpp
  ${PROJECT_SOURCE_DIR}/can_backend/src/emulator_commissioning.cpp)
target_include_directories(kr210_fuzz_canopen PUBLIC ${PROJECT_SOURCE_DIR}/can_backend/include
                                                     ${PROJECT_SOURCE_DIR}/config/include)
target_compile_options(kr210_fuzz_canopen PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                                  -fno-sanitize-recover=all -g -O1)
target_link_libraries(kr210_fuzz_canopen PRIVATE kr210_warnings)

foreach(target IN ITEMS codec emulator)
  add_executable(kr210_fuzz_${target} ${PROJECT_SOURCE_DIR}/fuzz/${target}_fuzz.cpp)
  target_compile_options(kr210_fuzz_${target} PRIVATE ${fuzz_flags})
  target_link_options(kr210_fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(kr210_fuzz_${target} PRIVATE kr210_fuzz_canopen kr210_warnings)
endforeach()

# Every config loader (fuzz/config_fuzz.cpp): the config sources instrumented, kinematics not
# (the robot loader only calls into it once the file has been read).
file(GLOB fuzz_config_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/config/src/*.cpp)
add_library(kr210_fuzz_config_lib STATIC ${fuzz_config_sources})
target_include_directories(kr210_fuzz_config_lib PUBLIC ${PROJECT_SOURCE_DIR}/config/include)
target_compile_definitions(kr210_fuzz_config_lib
                           PUBLIC KR210_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
target_compile_options(kr210_fuzz_config_lib PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                                     -fno-sanitize-recover=all -g -O1)
target_link_libraries(kr210_fuzz_config_lib PUBLIC kr210::kinematics Eigen3::Eigen yaml-cpp
                                            PRIVATE kr210_warnings)

add_executable(kr210_fuzz_config ${PROJECT_SOURCE_DIR}/fuzz/config_fuzz.cpp)
target_compile_options(kr210_fuzz_config PRIVATE ${fuzz_flags})
target_link_options(kr210_fuzz_config PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(kr210_fuzz_config PRIVATE kr210_fuzz_config_lib kr210_warnings)

# The real-time plane's datagram decoders (streaming/src/datagram.cpp has no dependency beyond
# the standard library).
add_executable(kr210_fuzz_datagram ${PROJECT_SOURCE_DIR}/fuzz/datagram_fuzz.cpp
                                   ${PROJECT_SOURCE_DIR}/streaming/src/datagram.cpp)
target_include_directories(kr210_fuzz_datagram PRIVATE ${PROJECT_SOURCE_DIR}/streaming/include)
target_compile_options(kr210_fuzz_datagram PRIVATE ${fuzz_flags})
target_link_options(kr210_fuzz_datagram PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(kr210_fuzz_datagram PRIVATE kr210_warnings)

# The control plane's request parsers (fuzz/request_fuzz.cpp): server/src/request.cpp
# instrumented; nlohmann-json is header-only and instrumented with it.
add_library(kr210_fuzz_request_lib STATIC ${PROJECT_SOURCE_DIR}/server/src/request.cpp)
target_include_directories(kr210_fuzz_request_lib PUBLIC ${PROJECT_SOURCE_DIR}/server/include
                                                         ${PROJECT_SOURCE_DIR}/kinematics/include)
target_compile_options(kr210_fuzz_request_lib PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                                      -fno-sanitize-recover=all -g -O1)
target_link_libraries(kr210_fuzz_request_lib PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                                             PRIVATE kr210_warnings)
add_executable(kr210_fuzz_request ${PROJECT_SOURCE_DIR}/fuzz/request_fuzz.cpp)
target_compile_options(kr210_fuzz_request PRIVATE ${fuzz_flags})
target_link_options(kr210_fuzz_request PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(kr210_fuzz_request PRIVATE kr210_fuzz_request_lib kr210_warnings)

# The RSI packet parsers (rsi_backend/src/protocol.cpp has no dependency beyond the standard
# library).
add_executable(kr210_fuzz_rsi ${PROJECT_SOURCE_DIR}/fuzz/rsi_fuzz.cpp
                              ${PROJECT_SOURCE_DIR}/rsi_backend/src/protocol.cpp)
target_include_directories(kr210_fuzz_rsi PRIVATE ${PROJECT_SOURCE_DIR}/rsi_backend/include)
target_compile_options(kr210_fuzz_rsi PRIVATE ${fuzz_flags})
target_link_options(kr210_fuzz_rsi PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(kr210_fuzz_rsi PRIVATE kr210_warnings)
