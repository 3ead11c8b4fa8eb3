tdm_test(embedded_run_test SOURCES embedded_run_test.cc
  LIBS tdm_apps tdm_planner_node tdm_actor_node tdm_actor_mujoco tdm_proto tdm_wire LABELS integration TIMEOUT 300)
target_compile_definitions(embedded_run_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

tdm_test(bridge_learning_test SOURCES bridge_learning_test.cc
  LIBS tdm_apps tdm_actor_node tdm_actor_hardware tdm_actor_mujoco tdm_proto tdm_wire LABELS integration TIMEOUT 2400
  PROCESSORS 2)  # a two-thread learner: nothing else beside it
target_compile_definitions(bridge_learning_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(tdm-inject inject_main.cc)
target_link_libraries(tdm-inject PRIVATE tdm_wire tdm_warnings)
add_executable(tdm-flood flood_main.cc)
target_link_libraries(tdm-flood PRIVATE tdm_wire tdm_warnings)

# floods of big, mid-sized and random-channel datagrams at a running point2d run: every node's
# RSS stays under 300 MB and the run reaches its budget (TDM_FLOOD_S seconds each, default 10)
add_test(NAME flood.rss_bounded
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/flood_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_property(TEST flood.rss_bounded APPEND PROPERTY DEPENDS tdm-flood)
set_tests_properties(flood.rss_bounded PROPERTIES LABELS integration TIMEOUT 600 RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "PASS \\(flood\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(" SKIP_REGULAR_EXPRESSION "SKIP \\(flood\\)")

# real processes over udpm on loopback (needs a multicast route; .ci/run adds it)
foreach(case learn kill_actor kill_learner bad_messages planner bridge model_based)
  add_test(NAME processes.${case}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/processes_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${case})
  set_property(TEST processes.${case} APPEND PROPERTY DEPENDS tdm-inject)
  set_tests_properties(processes.${case} PROPERTIES LABELS integration TIMEOUT 240 RUN_SERIAL TRUE
    PASS_REGULAR_EXPRESSION "PASS \\(${case}\\)" FAIL_REGULAR_EXPRESSION "FAIL \\("
    SKIP_REGULAR_EXPRESSION "SKIP \\(${case}\\)")
endforeach()

# the experiment runner and the plot command (deploy/experiment.py, deploy/plot.py)
add_test(NAME experiment.runner_summary_resume_plot
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiment_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(experiment.runner_summary_resume_plot PROPERTIES LABELS integration TIMEOUT 300
  PASS_REGULAR_EXPRESSION "PASS \\(experiment\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(")

# tdm-eval on TDM, baseline and model-based runs, with --trace
add_test(NAME eval.every_run_kind
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(eval.every_run_kind PROPERTIES LABELS integration TIMEOUT 300
  PASS_REGULAR_EXPRESSION "PASS \\(eval\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(")

# run folders are never replaced silently; SIGTERM / SIGINT leave a checkpoint to resume
add_test(NAME run_safety.folders_and_signals
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_safety_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(run_safety.folders_and_signals PROPERTIES LABELS integration TIMEOUT 300
  PASS_REGULAR_EXPRESSION "PASS \\(run_safety\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(")

# kill -9 at random moments during checkpointing, 100 times; a full disk (root only)
add_test(NAME crash_safety.kill9_and_full_disk
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/crash_safety_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(crash_safety.kill9_and_full_disk PROPERTIES LABELS integration TIMEOUT 400
  PASS_REGULAR_EXPRESSION "PASS \\(crash_safety\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(")

# every binary: --help, --version, a bad flag; nodes refuse to start without a key
add_test(NAME cli.help_version_bad_flag COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(cli.help_version_bad_flag PROPERTIES LABELS integration TIMEOUT 60
  PASS_REGULAR_EXPRESSION "PASS \\(cli\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(")

# the installed tdm: cmake --install, find_package(tdm) from another project, tdm-train from
# another directory, and the Debian package (installed with dpkg where the test runs as root)
add_test(NAME install.package_find_package_train
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install.package_find_package_train PROPERTIES LABELS integration TIMEOUT 600
  PASS_REGULAR_EXPRESSION "PASS \\(install\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(" SKIP_REGULAR_EXPRESSION "SKIP \\(install\\)")

# two hosts as network namespaces: a run across them with ttl=1, and ttl=0 named by both sides
add_test(NAME multihost.netns_ttl
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/multihost_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(multihost.netns_ttl PROPERTIES LABELS integration TIMEOUT 240 RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "PASS \\(multihost\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(" SKIP_REGULAR_EXPRESSION "SKIP \\(multihost\\)")

# a run through LCM's TCP service (tcpq://), and the lcm-spy types jar built without CMake
add_test(NAME multihost.tcpq
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tcpq_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(multihost.tcpq PROPERTIES LABELS integration TIMEOUT 240 RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "PASS \\(tcpq\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(" SKIP_REGULAR_EXPRESSION "SKIP \\(tcpq\\)")

# deploy/launch.sh: overlays, planner start from the resolved config, refused configs stop it
add_test(NAME launch.overlay_planner_refusal
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/launch_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(launch.overlay_planner_refusal PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "PASS \\(launch\\)" FAIL_REGULAR_EXPRESSION "FAIL \\(" SKIP_REGULAR_EXPRESSION "SKIP \\(launch\\)")
