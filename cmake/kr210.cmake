# Shared build settings for every kr210ctl target.
include(GoogleTest)

# Warnings live on one INTERFACE target that our targets link PRIVATE, so they never leak into
# exported flags. -Werror only with KR210_WERROR (the presets and CI): a packager's or a user's
# plain build with another compiler version must not fail on a new or a false warning.
add_library(kr210_warnings INTERFACE)
target_compile_options(kr210_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(KR210_WERROR)
  target_compile_options(kr210_warnings INTERFACE -Werror)
endif()

add_library(kr210_sanitizers INTERFACE)
if(KR210_SANITIZE)
  target_compile_options(kr210_sanitizers INTERFACE -fsanitize=address,undefined
                                                    -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(kr210_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

# kr210_add_module(NAME <module> [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# One library per top-level folder: headers in <module>/include/kr210/<module>/, sources in
# <module>/src/ (every .cpp there is part of the module).
function(kr210_add_module)
  cmake_parse_arguments(ARG "" "NAME" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(sources)
    add_library(kr210_${ARG_NAME} STATIC ${sources})
    # Build-tree and installed include paths; the warning and sanitizer targets only in the build
    # tree, so the exported targets (cmake/install.cmake) carry neither.
    target_include_directories(kr210_${ARG_NAME} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                        $<INSTALL_INTERFACE:include>)
    target_link_libraries(kr210_${ARG_NAME} PUBLIC ${ARG_PUBLIC_DEPS} $<BUILD_INTERFACE:kr210_sanitizers>
                                            PRIVATE ${ARG_PRIVATE_DEPS} $<BUILD_INTERFACE:kr210_warnings>)
    target_compile_features(kr210_${ARG_NAME} PUBLIC cxx_std_20)
    set_target_properties(kr210_${ARG_NAME} PROPERTIES EXPORT_NAME ${ARG_NAME})
  else()
    add_library(kr210_${ARG_NAME} INTERFACE)
    target_include_directories(kr210_${ARG_NAME} INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                           $<INSTALL_INTERFACE:include>)
    set_target_properties(kr210_${ARG_NAME} PROPERTIES EXPORT_NAME ${ARG_NAME})
    target_link_libraries(kr210_${ARG_NAME} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  add_library(kr210::${ARG_NAME} ALIAS kr210_${ARG_NAME})
endfunction()

# kr210_test_debug_info(<target>)
# Optimised builds with debug info give test executables line tables only (-g1): enough for
# backtraces and for gdb to name the failing line, and it halves their compile time (full DWARF
# for GoogleTest and Eigen costs as much as the code itself). The libraries and tools keep -g;
# KR210_FULL_TEST_DEBUG_INFO=ON, or the Debug `asan` preset, gives the tests full debug info.
function(kr210_test_debug_info target)
  if(CMAKE_BUILD_TYPE STREQUAL "RelWithDebInfo" AND NOT KR210_FULL_TEST_DEBUG_INFO)
    target_compile_options(${target} PRIVATE -g1)
  endif()
endfunction()

# kr210_add_test(NAME <exe> SOURCES ... LIBS ...)
# One GoogleTest executable per module. Each test case becomes a CTest test. Its label comes from
# the suite name: suites ending in Timing get `timing`, in Sim `sim`, in Vcan `vcan`, the rest `unit`.
function(kr210_add_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                                            Eigen3::Eigen kr210_warnings kr210_sanitizers)
  # Header-only helpers shared by the tests (tests/support/*.hpp).
  target_include_directories(${ARG_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(${ARG_NAME} PRIVATE KR210_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 KR210_BINARY_DIR="${PROJECT_BINARY_DIR}")
  kr210_test_debug_info(${ARG_NAME})
  # Unoptimised sanitizer build: GoogleTest and Eigen are parsed once per test executable, not once
  # per test file (a minute of its build). Not at -O2: GCC 12 then reports a false -Warray-bounds
  # in std::string (forming offset out of the bounds of an inlined temporary).
  if(KR210_SANITIZE)
    target_precompile_headers(${ARG_NAME} PRIVATE <gtest/gtest.h> <Eigen/Dense> <string> <vector>)
  endif()
  # Test files are small and most of their compile time is GoogleTest, Eigen and nlohmann-json:
  # compiled a few files per translation unit, each header is parsed and instantiated once per
  # batch, not once per file (KR210_UNITY_TESTS=OFF: one file per unit, e.g. to bisect a clash).
  if(KR210_UNITY_TESTS)
    set_target_properties(${ARG_NAME} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  gtest_discover_tests(${ARG_NAME} TEST_FILTER "-*Timing.*:*Sim.*:*Vcan.*"
                       PROPERTIES LABELS unit TIMEOUT ${ARG_TIMEOUT} DISCOVERY_TIMEOUT 60)
  foreach(kind IN ITEMS Timing Sim Vcan)
    string(TOLOWER ${kind} label)
    gtest_discover_tests(${ARG_NAME} TEST_FILTER "*${kind}.*" TEST_SUFFIX ""
                         PROPERTIES LABELS ${label} TIMEOUT ${ARG_TIMEOUT} DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()
