# Install and export rules, the CMake package config and the Debian package (cpack -G DEB).
#
# `cmake --install BUILD --prefix P` puts the static libraries in P/lib, the public headers in
# P/include/kr210/<module>/, kr210ctl and kr210-drives in P/bin, the default configuration files in
# P/share/kr210/config (found from the executable's location at run time), and the package config
# in P/lib/cmake/kr210, so that an outside project writes
#   find_package(kr210 CONFIG REQUIRED COMPONENTS kinematics motion)
#   target_link_libraries(app PRIVATE kr210::motion)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(KR210_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/kr210)
set(KR210_INSTALL_CONFIGDIR ${CMAKE_INSTALL_DATADIR}/kr210/config)

# One export set per module, so that a component loads only its own outside dependencies.
foreach(module IN ITEMS kinematics motion config collision planning hal control sim_backend
                       can_backend streaming server)
  if(NOT TARGET kr210_${module})
    continue()
  endif()
  install(TARGETS kr210_${module} EXPORT kr210-${module}-targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${module}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          COMPONENT dev)
  install(EXPORT kr210-${module}-targets NAMESPACE kr210:: FILE kr210-${module}-targets.cmake
          DESTINATION ${KR210_INSTALL_CMAKEDIR} COMPONENT dev)
endforeach()

foreach(tool IN ITEMS kr210ctl kr210-drives kr210-krc)
  if(TARGET ${tool})
    install(TARGETS ${tool} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
  endif()
endforeach()

install(FILES ${PROJECT_SOURCE_DIR}/config/kr210.yaml ${PROJECT_SOURCE_DIR}/config/scene.yaml
              ${PROJECT_SOURCE_DIR}/config/controller.yaml ${PROJECT_SOURCE_DIR}/config/can.yaml
              ${PROJECT_SOURCE_DIR}/config/frames.yaml ${PROJECT_SOURCE_DIR}/config/rsi.yaml
        DESTINATION ${KR210_INSTALL_CONFIGDIR} COMPONENT runtime)
# The KRC side of --backend rsi (docs/rsi.md), to copy onto the KR C4.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/rsi DESTINATION ${KR210_INSTALL_CONFIGDIR}
        COMPONENT runtime)
if(EXISTS ${PROJECT_SOURCE_DIR}/LICENSE)
  install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
endif()

# The browser pendant that `kr210ctl serve` serves: tools/viewer/build (node, outside the CMake
# build) writes it to build/viewer/pendant/ of the checkout. Installed to P/share/kr210/pendant when
# it is built (OPTIONAL: a tree without node still installs), and found at run time from the
# executable's location like the config (tools/kr210ctl/pendant_page.hpp).
set(KR210_INSTALL_PENDANTDIR ${CMAKE_INSTALL_DATADIR}/kr210/pendant)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/build/viewer/pendant/ DESTINATION ${KR210_INSTALL_PENDANTDIR}
        COMPONENT runtime OPTIONAL)

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/kr210Config.cmake.in
                              ${PROJECT_BINARY_DIR}/kr210Config.cmake
                              INSTALL_DESTINATION ${KR210_INSTALL_CMAKEDIR}
                              PATH_VARS KR210_INSTALL_CONFIGDIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/kr210ConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/kr210Config.cmake ${PROJECT_BINARY_DIR}/kr210ConfigVersion.cmake
        DESTINATION ${KR210_INSTALL_CMAKEDIR} COMPONENT dev)

# The build tree looks like an install tree to the run-time config lookup: BUILD/share/kr210/config
# is the source tree's config folder (executables and tests find it among their ancestors).
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/kr210)
file(CREATE_LINK ${PROJECT_SOURCE_DIR}/config ${PROJECT_BINARY_DIR}/${KR210_INSTALL_CONFIGDIR}
     SYMBOLIC)
# Likewise BUILD/share/kr210/pendant: a link to the checkout's build/viewer/pendant (dangling until
# tools/viewer/build has run).
file(CREATE_LINK ${PROJECT_SOURCE_DIR}/build/viewer/pendant ${PROJECT_BINARY_DIR}/${KR210_INSTALL_PENDANTDIR}
     SYMBOLIC)

# cpack -G DEB: one package with the tools, the configuration, the libraries and headers.
set(CPACK_PACKAGE_NAME kr210ctl)
set(CPACK_PACKAGE_VENDOR "kr210ctl")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Real-time pick-and-place controller for the KUKA KR210: tools, config, C++ libraries")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "kr210ctl maintainers <kr210ctl@localhost>")
set(CPACK_DEBIAN_PACKAGE_SECTION devel)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# The executables' shared libraries (yaml-cpp, spdlog, fmt, ODE, ...) from dpkg-shlibdeps; the
# headers need Eigen, and the package config finds yaml-cpp and spdlog for those components.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_STRIP_FILES ON)  # the RelWithDebInfo build carries debug info: 114 MB unstripped
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS
    "libeigen3-dev (>= 3.4), libyaml-cpp-dev, libspdlog-dev, nlohmann-json3-dev, libcivetweb-dev")
if(EXISTS ${PROJECT_SOURCE_DIR}/LICENSE)
  set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
endif()
include(CPack)
