# LCM types (package tdm) -> generated C++ headers (tdm_lcmtypes), the codec and LcmBus
# (tdm_wire), and a Java jar of the same types for lcm-spy (tdm_lcmtypes_jar, optional).
# Debian's LCM 1.3.1 ships no CMake package: LCM_GEN and LCM_LIBRARY come from the top
# CMakeLists.txt (find_program / find_library).

set(TDM_LCM_TYPES
  lcmt_transition_batch
  lcmt_weights_chunk
  lcmt_learner_control
  lcmt_node_stats
  lcmt_plan_request
  lcmt_plan_reply
  lcmt_robot_command
  lcmt_robot_status
  lcmt_robot_estop
)
set(TDM_LCM_FILES "")
foreach(type IN LISTS TDM_LCM_TYPES)
  list(APPEND TDM_LCM_FILES ${CMAKE_CURRENT_SOURCE_DIR}/${type}.lcm)
endforeach()
set(TDM_LCM_FILES ${TDM_LCM_FILES} PARENT_SCOPE)  # python/ generates its types from them too

# ---- C++: headers land in ${GEN_DIR}/tdm/lcmt_*.hpp; includes read "tdm/lcmt_x.hpp"
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(LCM_HPP "")
foreach(type IN LISTS TDM_LCM_TYPES)
  list(APPEND LCM_HPP ${GEN_DIR}/tdm/${type}.hpp)
endforeach()
add_custom_command(
  OUTPUT ${LCM_HPP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN_DIR}
  COMMAND ${LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${GEN_DIR} ${TDM_LCM_FILES}
  DEPENDS ${TDM_LCM_FILES}
  COMMENT "lcm-gen --cpp: tdm LCM types"
  VERBATIM)
add_custom_target(tdm_lcmtypes_gen DEPENDS ${LCM_HPP})

add_library(tdm_lcmtypes INTERFACE)
add_dependencies(tdm_lcmtypes tdm_lcmtypes_gen)
# SYSTEM: warnings inside generated code must not break -Werror builds
target_include_directories(tdm_lcmtypes SYSTEM INTERFACE $<BUILD_INTERFACE:${GEN_DIR}>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)

# ---- tdm_wire: codec (the only code that knows the wire), weights chunking, LcmBus
add_library(tdm_wire)
target_sources(tdm_wire PRIVATE
  codec.cc
  codec_validate.cc
  weights.cc
  lcm_bus.cc
  auth_bus.cc
  auth_keys.cc
  auth_flags.cc
  node_bus.cc
)
target_include_directories(tdm_wire PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)
# the generated headers only need lcm/lcm_coretypes.h (inline); the library itself is
# used by lcm_bus.cc alone
target_link_libraries(tdm_wire
  PUBLIC tdm_common tdm_lcmtypes
  PRIVATE ${LCM_LIBRARY} PkgConfig::SODIUM tdm_warnings)

# ---- Java jar for lcm-spy (optional: needs javac, jar and lcm.jar from liblcm-java)
find_program(TDM_JAVAC javac)
find_program(TDM_JAR jar)
find_file(TDM_LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
if(TDM_JAVAC AND TDM_JAR AND TDM_LCM_JAR)
  set(JAVA_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/java)
  set(JAVA_CLASSES_DIR ${CMAKE_CURRENT_BINARY_DIR}/java_classes)
  set(TDM_LCMTYPES_JAR ${PROJECT_BINARY_DIR}/lcmtypes/tdm_lcmtypes.jar)
  set(LCM_JAVA "")
  foreach(type IN LISTS TDM_LCM_TYPES)
    list(APPEND LCM_JAVA ${JAVA_GEN_DIR}/tdm/${type}.java)
  endforeach()
  add_custom_command(
    OUTPUT ${TDM_LCMTYPES_JAR}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${JAVA_GEN_DIR} ${JAVA_CLASSES_DIR}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${JAVA_GEN_DIR} ${JAVA_CLASSES_DIR}
    COMMAND ${LCM_GEN} --java --jpath ${JAVA_GEN_DIR} ${TDM_LCM_FILES}
    COMMAND ${TDM_JAVAC} -nowarn -encoding UTF-8 -cp ${TDM_LCM_JAR} -d ${JAVA_CLASSES_DIR} ${LCM_JAVA}
    COMMAND ${TDM_JAR} cf ${TDM_LCMTYPES_JAR} -C ${JAVA_CLASSES_DIR} .
    DEPENDS ${TDM_LCM_FILES}
    COMMENT "lcm-gen --java + javac + jar: ${TDM_LCMTYPES_JAR} (for lcm-spy)"
    VERBATIM)
  add_custom_target(tdm_lcmtypes_jar ALL DEPENDS ${TDM_LCMTYPES_JAR})
else()
  message(STATUS "tdm: skipping tdm_lcmtypes_jar (lcm-spy types): javac='${TDM_JAVAC}' "
                 "jar='${TDM_JAR}' lcm.jar='${TDM_LCM_JAR}'; install default-jdk-headless and liblcm-java")
endif()
