# What `cmake --install` puts where, the CMake package another project finds with
# find_package(tdm), and the Debian package `cpack -G DEB` makes from the same rules.
#
#   bin/                      every tdm-* binary
#   lib/libtdm_run.so.0       a trained run for C++ programs (<tdm/run_reader.h>; shared, only
#                             tdm::run's symbols exported)
#   lib/                      the libraries a program talking to a run needs (static):
#                             tdm_common, tdm_wire (+ the generated LCM types), tdm_learner,
#                             tdm_actor, tdm_planner
#   include/tdm/...           their headers, as the source tree names them ("lcmtypes/auth_bus.h",
#                             "tdm/lcmt_learner_control.hpp"), and tdm/run_reader.h
#   lib/cmake/tdm/            tdmConfig.cmake: targets tdm::tdm_common, tdm::tdm_wire, ..., tdm::tdm_run
#   share/man/man1/           a page per binary, from its --help (help2man, when it is there)
#   share/tdm/configs/        the experiment configs (deploy/configs)
#   share/tdm/models/         the tasks' MJCF models (built into the binaries; here to read or adapt)
#   share/tdm/deploy/         launch.sh, experiment.py, plot.py (and docs/paper_curves.json they read)
#   share/doc/tdm/examples/   a C++ program that loads a trained run and acts (examples/cpp)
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
          PATTERN "node" EXCLUDE PATTERN "run" EXCLUDE PATTERN "mujoco" EXCLUDE PATTERN "hardware" EXCLUDE)
endforeach()
# auth_bus.h names the flags every node takes (common/proto/cli.h, protobuf-free)
install(FILES ${PROJECT_SOURCE_DIR}/common/proto/cli.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm/common/proto
        COMPONENT dev)
install(DIRECTORY ${PROJECT_BINARY_DIR}/lcmtypes/generated/tdm/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm/tdm
        COMPONENT dev FILES_MATCHING PATTERN "*.hpp")
# the trained-run reader: the shared library is the runtime package's, its header and link the -dev one's
install(TARGETS tdm_run EXPORT tdmTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev)
install(FILES ${PROJECT_SOURCE_DIR}/apps/run_reader.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tdm COMPONENT dev)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/examples/cpp/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples/cpp COMPONENT dev)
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
install(DIRECTORY ${PROJECT_SOURCE_DIR}/actor/mujoco/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tdm/models
        COMPONENT runtime FILES_MATCHING PATTERN "*.xml")
install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/launch.sh ${PROJECT_SOURCE_DIR}/deploy/experiment.py
                 ${PROJECT_SOURCE_DIR}/deploy/plot.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tdm/deploy COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/docs/paper_curves.json DESTINATION ${CMAKE_INSTALL_DATADIR}/tdm/docs
        COMPONENT runtime)

# man pages from each binary's --help and --version
find_program(HELP2MAN help2man)
if(HELP2MAN)
  set(tdm_man_pages "")
  foreach(bin IN LISTS TDM_BINARIES)
    set(page ${PROJECT_BINARY_DIR}/man/${bin}.1)
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
      COMMAND ${HELP2MAN} --no-info --no-discard-stderr --section=1 --source=tdm --output=${page} $<TARGET_FILE:${bin}>
      DEPENDS ${bin} COMMENT "man page ${bin}.1" VERBATIM)
    list(APPEND tdm_man_pages ${page})
  endforeach()
  add_custom_target(tdm_man_pages ALL DEPENDS ${tdm_man_pages})
  install(FILES ${tdm_man_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT runtime)
else()
  message(STATUS "help2man not found: no man pages (Debian: apt-get install help2man)")
endif()

# Debian packages: cpack -G DEB in the build folder makes two from the same rules.
#   tdm      (runtime) binaries, libtdm_run.so, configs, models, scripts, man pages, the Python
#            package: it depends on runtime libraries only (read off the binaries by
#            dpkg-shlibdeps), python3 and numpy, and recommends what --video needs
#   tdm-dev  headers, static libraries, the CMake package and the C++ example: it depends on tdm
#            and the -dev packages the CMake package finds
set(CPACK_PACKAGE_NAME tdm)
set(CPACK_PACKAGE_VENDOR "tdm developers")
set(CPACK_PACKAGE_CONTACT "tdm developers <tdm@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Temporal Difference Models: distributed learner, actors and MPC planner")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME tdm)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "")
if(TDM_BUILD_PYTHON)
  set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "python3, python3-numpy")  # the tdm Python package
endif()
# tdm-eval --video and render(): MuJoCo offscreen on Mesa's EGL, encoded by ffmpeg
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "libegl-mesa0, libgl1-mesa-dri, ffmpeg, gnuplot-nox")
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "TDM programs: learner, actors, planner, tools, Python package")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME tdm-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "tdm (= ${PROJECT_VERSION}), libeigen3-dev, libspdlog-dev, liblcm-dev, libsodium-dev, pkg-config")
set(CPACK_COMPONENT_DEV_DESCRIPTION "TDM headers, static libraries and CMake package")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
