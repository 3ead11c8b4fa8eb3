tdm_test(replay_buffer_test SOURCES replay_buffer_test.cc LIBS tdm_learner)
tdm_test(relabel_test SOURCES relabel_test.cc LIBS tdm_learner)
tdm_test(tdm_targets_test SOURCES tdm_targets_test.cc LIBS tdm_learner)
tdm_test(tdm_learner_test SOURCES tdm_learner_test.cc LIBS tdm_learner)
tdm_test(dynamics_learner_test SOURCES dynamics_learner_test.cc LIBS tdm_learner)
tdm_test(rate_limiter_test SOURCES rate_limiter_test.cc LIBS tdm_learner)

# tdm-train's command line: a bad config exits with code 2 and names every bad field
add_test(NAME tdm_train.bad_config_exits_2
  COMMAND sh -c "$<TARGET_FILE:tdm-train> --config ${PROJECT_SOURCE_DIR}/deploy/configs/point2d.pbtxt --set optim.batch_size=-1 --set relabel.tau_max=-2 2>&1; echo exit_code=$?"
  WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
set_tests_properties(tdm_train.bad_config_exits_2 PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "relabel.tau_max: -2.*optim.batch_size: -1.*exit_code=2")
tdm_test(replay_snapshot_test SOURCES run/replay_snapshot_test.cc LIBS tdm_learner_run tdm_wire)
tdm_test(episode_assembler_test SOURCES node/episode_assembler_test.cc LIBS tdm_learner_node)
tdm_test(progress_test SOURCES run/progress_test.cc LIBS tdm_learner_run tdm_proto)
