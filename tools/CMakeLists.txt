# Executables. Only these know the concrete backends.

# kr210ctl: every tools/kr210ctl/*.cpp is part of it. A subcommand lives in its own file and
# registers itself (see command.hpp), so adding one touches no other file.
file(GLOB kr210ctl_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kr210ctl/*.cpp)
add_executable(kr210ctl ${kr210ctl_sources})
target_include_directories(kr210ctl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/kr210ctl)
# Every --json output is written with nlohmann-json (found in the top CMakeLists.txt).
target_link_libraries(kr210ctl PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog
                                       Threads::Threads kr210_warnings kr210_sanitizers)
foreach(module IN ITEMS kinematics motion config collision hal planning control streaming server sim_backend can_backend rsi_backend)
  if(TARGET kr210::${module})
    target_link_libraries(kr210ctl PRIVATE kr210::${module})
  endif()
endforeach()
target_compile_definitions(kr210ctl PRIVATE KR210_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                           KR210_VERSION="${PROJECT_VERSION}")
# CLI11 2.1 (Debian 12) is header-only and costs ~15 s of code generation in every file that
# includes it; compiling the subcommands in two batches keeps that to twice per build.
set_target_properties(kr210ctl PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)

# kr210_bench: Google Benchmark, every tools/benchmarks/*.cpp.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cpp)
if(bench_sources AND KR210_BUILD_BENCHMARKS)
  add_executable(kr210_bench ${bench_sources})
  target_link_libraries(kr210_bench PRIVATE benchmark::benchmark benchmark::benchmark_main Threads::Threads kr210_warnings
                                            kr210_sanitizers)
  foreach(module IN ITEMS kinematics motion config collision hal planning control streaming server sim_backend can_backend rsi_backend)
    if(TARGET kr210::${module})
      target_link_libraries(kr210_bench PRIVATE kr210::${module})
    endif()
  endforeach()
  target_compile_definitions(kr210_bench PRIVATE KR210_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Other executables (the drive emulator, ...) add their own CMakeLists.txt in a sub-folder.
file(GLOB tool_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS tool_dirs)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
