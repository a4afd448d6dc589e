# kr210::server: the control plane of `kr210ctl serve` (civetweb HTTP + WebSocket, job queue,
# bearer-token access) over control::Controller. Debian: libcivetweb-dev. Its CMake package
# config names /usr/bin/civetweb, which the -dev package does not ship, so the library is found
# by hand.
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
if(NOT TARGET kr210_civetweb)
  add_library(kr210_civetweb INTERFACE)
  target_include_directories(kr210_civetweb SYSTEM INTERFACE ${CIVETWEB_INCLUDE_DIR})
  target_link_libraries(kr210_civetweb INTERFACE ${CIVETWEB_LIBRARY} ${CMAKE_DL_LIBS})
endif()
kr210_add_module(NAME server PUBLIC_DEPS kr210::control kr210::config kr210::kinematics
                 nlohmann_json::nlohmann_json
                 PRIVATE_DEPS $<BUILD_INTERFACE:kr210_civetweb> spdlog::spdlog Threads::Threads)
# Installed (cmake/install.cmake), the static library's consumers link civetweb from the system
# library path (libcivetweb-dev) and dl.
target_link_libraries(kr210_server INTERFACE $<INSTALL_INTERFACE:civetweb ${CMAKE_DL_LIBS}>)
