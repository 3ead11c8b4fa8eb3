# The Python package `tdm` (pybind11 from Debian): build/python/tdm/ holds the pure-Python
# files, the _tdm extension and the message types lcm-gen -p writes (tdm.lcmtypes).
# PYTHONPATH=build/python makes it importable; cmake --install puts it in dist-packages.
set(TDM_PY_DIR ${PROJECT_BINARY_DIR}/python/tdm)
pybind11_add_module(_tdm MODULE tdm_module.cc)
target_link_libraries(_tdm PRIVATE tdm_apps tdm_actor_mujoco tdm_planner tdm_wire tdm_proto tdm_warnings)
set_target_properties(_tdm PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${TDM_PY_DIR})

set(TDM_PY_SOURCES tdm/__init__.py tdm/eventlog.py tdm/gym.py tdm/spaces.py)
set(TDM_PY_COPIES "")
foreach(f IN LISTS TDM_PY_SOURCES)
  add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/python/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${PROJECT_BINARY_DIR}/python/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f} VERBATIM)
  list(APPEND TDM_PY_COPIES ${PROJECT_BINARY_DIR}/python/${f})
endforeach()
# lcm-gen -p names the package after the types' package (tdm); it goes under tdm/lcmtypes
set(TDM_PY_GEN ${PROJECT_BINARY_DIR}/python/gen)
add_custom_command(OUTPUT ${TDM_PY_DIR}/lcmtypes/__init__.py
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${TDM_PY_GEN} ${TDM_PY_DIR}/lcmtypes
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TDM_PY_GEN}
  COMMAND ${LCM_GEN} -p --ppath ${TDM_PY_GEN} ${TDM_LCM_FILES}
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${TDM_PY_GEN}/tdm ${TDM_PY_DIR}/lcmtypes
  DEPENDS ${TDM_LCM_FILES}
  COMMENT "lcm-gen -p: tdm.lcmtypes"
  VERBATIM)
add_custom_target(tdm_python ALL DEPENDS ${TDM_PY_COPIES} ${TDM_PY_DIR}/lcmtypes/__init__.py _tdm)

# Debian's python3 looks in /usr/lib/python3/dist-packages
set(TDM_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING "Where cmake --install puts the tdm package")
install(DIRECTORY ${TDM_PY_DIR} DESTINATION ${TDM_PYTHON_INSTALL_DIR} COMPONENT runtime
        PATTERN "__pycache__" EXCLUDE)

if(TDM_BUILD_TESTS)
  add_test(NAME python.pytest COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest PROPERTIES LABELS integration TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;TDM_BUILD_DIR=${PROJECT_BINARY_DIR};TDM_SOURCE_DIR=${PROJECT_SOURCE_DIR};PATH=/usr/bin:$ENV{PATH}")
endif()
