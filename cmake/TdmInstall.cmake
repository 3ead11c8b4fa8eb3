# What `cmake --install` puts where, the CMake package another project finds with
# find_package(tdm), and the Debian package `cpack -G DEB` makes from the same rules.
#
#   bin/                      every tdm-* binary
#   lib/                      the libraries a program talking to a run needs (static):
#                             tdm_common, tdm_wire (+ the generated LCM types), tdm_learner,
#                             tdm_actor, tdm_planner
#   include/tdm/...           their headers, as the source tree names them ("lcmtypes/auth_bus.h",
#                             "tdm/lcmt_learner_control.hpp")
#   lib/cmake/tdm/            tdmConfig.cmake: targets tdm::tdm_common, tdm::tdm_wire, ...
#   share/tdm/configs/        the experiment configs (deploy/configs)
#   share/tdm/lcmtypes/       the .lcm message definitions (and tdm_lcmtypes.jar for lcm-spy,
#                             when Java was there to build it)
#   share/doc/tdm/            README, LICENSE, CITATION.cff
#   lib/python3/dist-packages/tdm   the Python package (python/CMakeLists.txt), when built

set(TDM_BINARIES tdm-train tdm-learner tdm-run tdm-actor tdm-planner tdm-eval tdm-robot-sim tdm-estop
                 tdm-keygen tdm-monitor)
install(TARGETS ${TDM_BINARIES} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# libraries with their usage requirements; tdm_warnings is an interface target static
# libraries name as link-only, so it goes into the export (it adds nothing to a consumer)
set(TDM_EXPORTED tdm_common tdm_lcmtypes tdm_wire tdm_learner tdm_actor tdm_planner tdm_warnings)
install(TARGETS ${TDM_EXPORTED} EXPORT tdmTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm)
foreach(dir common lcmtypes learner actor planner)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm/${dir} COMPONENT dev
          FILES_MATCHING PATTERN "*.h"
          PATTERN "node" EXCLUDE PATTERN "mujoco" EXCLUDE PATTERN "hardware" EXCLUDE)
endforeach()
# auth_bus.h names the flags every node takes (common/proto/cli.h, protobuf-free)
install(FILES ${PROJECT_SOURCE_DIR}/common/proto/cli.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm/common/proto
        COMPONENT dev)
install(DIRECTORY ${PROJECT_BINARY_DIR}/lcmtypes/generated/tdm/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm/tdm
        COMPONENT dev FILES_MATCHING PATTERN "*.hpp")
install(EXPORT tdmTargets NAMESPACE tdm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tdm COMPONENT dev)

include(CMakePackageConfigHelpers)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/tdmConfig.cmake.in ${PROJECT_BINARY_DIR}/tdmConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tdm)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/tdmConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/tdmConfig.cmake ${PROJECT_BINARY_DIR}/tdmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tdm COMPONENT dev)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/deploy/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tdm/configs
        COMPONENT runtime FILES_MATCHING PATTERN "*.pbtxt")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lcmtypes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tdm/lcmtypes
        COMPONENT runtime FILES_MATCHING PATTERN "*.lcm")
if(TARGET tdm_lcmtypes_jar)
  install(FILES ${PROJECT_BINARY_DIR}/lcmtypes/tdm_lcmtypes.jar DESTINATION ${CMAKE_INSTALL_DATADIR}/tdm/lcmtypes
          COMPONENT runtime)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/CITATION.cff
        DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)

# Debian package: cpack -G DEB in the build folder makes tdm_<version>_<arch>.deb; its
# dependencies are read off the binaries (dpkg-shlibdeps), plus the -dev packages the CMake
# package needs to be used
set(CPACK_PACKAGE_NAME tdm)
set(CPACK_PACKAGE_VENDOR "tdm developers")
set(CPACK_PACKAGE_CONTACT "tdm developers <tdm@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Temporal Difference Models: distributed learner, actors and MPC planner")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libeigen3-dev, libspdlog-dev, liblcm-dev, libsodium-dev, pkg-config")
if(TDM_BUILD_PYTHON)
  string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", python3, python3-numpy")  # the tdm Python package
endif()
# tdm-eval --video and render(): MuJoCo offscreen on Mesa's EGL, encoded by ffmpeg
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libegl-mesa0, libgl1-mesa-dri, ffmpeg")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
