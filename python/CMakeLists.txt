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

# the wheel: build/python/dist/tdm-<version>-<py>-<py>-<platform>.whl, for `pip install` into a venv
set(TDM_WHEEL_STAMP ${PROJECT_BINARY_DIR}/python/dist/wheel.stamp)
add_custom_command(OUTPUT ${TDM_WHEEL_STAMP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${PROJECT_BINARY_DIR}/python/dist
  COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_wheel.py ${TDM_PY_DIR} ${PROJECT_VERSION}
          ${PROJECT_BINARY_DIR}/python/dist
  COMMAND ${CMAKE_COMMAND} -E touch ${TDM_WHEEL_STAMP}
  DEPENDS tdm_python _tdm ${TDM_PY_COPIES} ${TDM_PY_DIR}/lcmtypes/__init__.py ${CMAKE_CURRENT_SOURCE_DIR}/make_wheel.py
  COMMENT "tdm wheel"
  VERBATIM)
add_custom_target(tdm_wheel ALL DEPENDS ${TDM_WHEEL_STAMP})

# Debian's python3 looks in /usr/lib/python3/dist-packages
set(TDM_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING "Where cmake --install puts the tdm package")
install(DIRECTORY ${TDM_PY_DIR} DESTINATION ${TDM_PYTHON_INSTALL_DIR} COMPONENT runtime
        PATTERN "__pycache__" EXCLUDE)
# Debian's python3 reads /usr/lib/python3/dist-packages (the .deb's place) and, for a prefix such
# as /usr/local, <prefix>/lib/python3.<minor>/dist-packages only: there a tdm.pth points it to
# the package (cmake --install with the default prefix)
install(CODE "
  if(NOT CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    set(_site \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/python3.${Python_VERSION_MINOR}/dist-packages\")
    file(MAKE_DIRECTORY \"\${_site}\")
    file(WRITE \"\${_site}/tdm.pth\" \"\${CMAKE_INSTALL_PREFIX}/${TDM_PYTHON_INSTALL_DIR}\\n\")
    message(STATUS \"Installing: \${_site}/tdm.pth\")
  endif()" COMPONENT runtime)

if(TDM_BUILD_TESTS)
  add_test(NAME python.pytest COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  # the wheel into a fresh venv, offline, used from outside the build tree
  add_test(NAME python.wheel_venv COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/wheel_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(python.wheel_venv PROPERTIES LABELS integration TIMEOUT 300
    PASS_REGULAR_EXPRESSION "PASS \\(wheel\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(" SKIP_REGULAR_EXPRESSION "SKIP \\(wheel\\)")
  set_tests_properties(python.pytest PROPERTIES LABELS integration TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;TDM_BUILD_DIR=${PROJECT_BINARY_DIR};TDM_SOURCE_DIR=${PROJECT_SOURCE_DIR};PATH=/usr/bin:$ENV{PATH}")
endif()
