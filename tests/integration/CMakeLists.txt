tdm_test(embedded_run_test SOURCES embedded_run_test.cc
  LIBS tdm_learner_node tdm_actor_node tdm_actor_mujoco tdm_proto tdm_wire LABELS integration TIMEOUT 300)
target_compile_definitions(embedded_run_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
