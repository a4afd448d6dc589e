# cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -P outside_project.cmake
# 1. cmake --install BUILD_DIR into WORK_DIR/prefix;
# 2. the README's "Use it as a library" CMakeLists.txt and main.cpp, taken from README.md itself
#    (so the README cannot drift), configured with only the prefix on CMAKE_PREFIX_PATH, built
#    and run: it must plan a PTP and print its duration;
# 2b. a project with find_package(kr210 COMPONENTS server streaming) links and runs;
# 3. the installed kr210ctl finds the installed default configuration (no source path);
# 4. no installed CMake file names the source or build tree.
foreach(var BUILD_DIR SOURCE_DIR WORK_DIR)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "${var} is not set")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})

# The example, as the README shows it: the first ```cmake and ```cpp blocks after the heading.
file(READ ${SOURCE_DIR}/README.md readme)
string(FIND "${readme}" "## Use it as a library" at)
if(at EQUAL -1)
  message(FATAL_ERROR "README.md has no section 'Use it as a library'")
endif()
string(SUBSTRING "${readme}" ${at} -1 section)
foreach(lang cmake cpp)
  string(FIND "${section}" "```${lang}\n" begin)
  if(begin EQUAL -1)
    message(FATAL_ERROR "README.md 'Use it as a library' has no ```${lang} block")
  endif()
  string(LENGTH "```${lang}\n" fence)
  math(EXPR begin "${begin} + ${fence}")
  string(SUBSTRING "${section}" ${begin} -1 rest)
  string(FIND "${rest}" "```" end)
  string(SUBSTRING "${rest}" 0 ${end} block_${lang})
endforeach()
set(project_dir ${WORK_DIR}/project)
file(WRITE ${project_dir}/CMakeLists.txt "${block_cmake}")
file(WRITE ${project_dir}/main.cpp "${block_cpp}")

run(${CMAKE_COMMAND} -S ${project_dir} -B ${WORK_DIR}/project-build -G Ninja
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/project-build)
file(GLOB exe ${WORK_DIR}/project-build/ptp_example)
if(NOT exe)
  message(FATAL_ERROR "the example built no executable ptp_example")
endif()
run(${exe})
if(NOT run_output MATCHES "PTP of [0-9.]+ s")
  message(FATAL_ERROR "unexpected output of the example: ${run_output}")
endif()
message(STATUS "example: ${run_output}")

# The control plane's libraries as components: server (the request gate) and streaming (the
# real-time plane's datagram codec), each linked and called.
set(planes_dir ${WORK_DIR}/planes)
file(WRITE ${planes_dir}/CMakeLists.txt [=[
cmake_minimum_required(VERSION 3.20)
project(planes_example LANGUAGES CXX)
find_package(kr210 CONFIG REQUIRED COMPONENTS server streaming)
add_executable(planes_example main.cpp)
target_link_libraries(planes_example PRIVATE kr210::server kr210::streaming)
]=])
file(WRITE ${planes_dir}/main.cpp [=[
#include <kr210/server/request.hpp>
#include <kr210/server/server.hpp>
#include <kr210/streaming/datagram.hpp>
#include <cstdint>
#include <cstdio>
#include <vector>
int main() {
  kr210::server::AccessPolicy policy;
  kr210::server::RequestHead head;
  head.method = "GET";
  head.path = "/api/v1/status";
  head.peer = "127.0.0.1";
  head.host = "evil.example";
  int status = 0;
  try {
    kr210::server::check_request(head, policy);
  } catch (const kr210::server::RequestError& e) {
    status = e.status();
  }
  const std::vector<std::uint8_t> bytes = {1, 2, 3};
  std::printf("gate %d crc %08x\n", status, static_cast<unsigned>(kr210::streaming::crc32(bytes)));
  return status == 421 ? 0 : 1;
}
]=])
run(${CMAKE_COMMAND} -S ${planes_dir} -B ${WORK_DIR}/planes-build -G Ninja
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/planes-build)
run(${WORK_DIR}/planes-build/planes_example)
if(NOT run_output MATCHES "gate 421 crc [0-9a-f]+")
  message(FATAL_ERROR "unexpected output of the server/streaming example: ${run_output}")
endif()
message(STATUS "server/streaming example: ${run_output}")

# The installed tool reads the installed default robot file.
if(EXISTS ${prefix}/bin/kr210ctl)
  run(${prefix}/bin/kr210ctl fk 0 0 0 0 0 0 --json)
  if(NOT run_output MATCHES "\"position\"")
    message(FATAL_ERROR "installed kr210ctl fk printed: ${run_output}")
  endif()
else()
  message(FATAL_ERROR "kr210ctl was not installed")
endif()
foreach(f kr210.yaml scene.yaml controller.yaml can.yaml)
  if(NOT EXISTS ${prefix}/share/kr210/config/${f})
    message(FATAL_ERROR "share/kr210/config/${f} was not installed")
  endif()
endforeach()

file(GLOB_RECURSE cmake_files ${prefix}/lib/cmake/kr210/*.cmake)
foreach(f IN LISTS cmake_files)
  file(READ ${f} text)
  foreach(tree ${SOURCE_DIR} ${BUILD_DIR})
    string(FIND "${text}" "${tree}" hit)
    if(NOT hit EQUAL -1)
      message(FATAL_ERROR "${f} names the tree ${tree}")
    endif()
  endforeach()
endforeach()
