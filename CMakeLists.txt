cmake_minimum_required(VERSION 3.25)
project(kr210ctl VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(KR210_WERROR "Treat compiler warnings as errors (the presets and CI turn it on)" OFF)
option(KR210_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(KR210_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
# The sanitizer build runs the unit tests only: it leaves out the benchmarks and the drive
# emulator's executable (their code is in the libraries the tests cover).
option(KR210_BUILD_BENCHMARKS "Build kr210_bench (Google Benchmark)" ON)
option(KR210_BUILD_EMULATOR_TOOL "Build kr210-drives, the drive emulator executable" ON)
option(KR210_FULL_TEST_DEBUG_INFO
       "Full debug info (-g) for the test executables of a RelWithDebInfo build (default: -g1)" OFF)
option(KR210_UNITY_TESTS "Compile the test files of each test executable in batches (unity build)" ON)
option(KR210_TARGET_CLONES
       "FK also as an x86-64-v3 (AVX2) copy chosen at load time (GCC, x86-64); OFF: portable code only"
       ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
find_package(fcl REQUIRED)  # Debian libfcl-dev: the imported target `fcl`

include(cmake/kr210.cmake)

# Modules in dependency order; each is one library target kr210::<name>.
foreach(module IN ITEMS kinematics motion config collision hal planning control streaming server sim_backend can_backend rsi_backend)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

add_subdirectory(tools)
include(cmake/install.cmake)

enable_testing()
add_subdirectory(tests)
