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
  ${PROJECT_SOURCE_DIR}/can_backend/src/drive_emulator.cpp)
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
