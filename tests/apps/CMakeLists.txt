# the programs' shared assemblies (apps/)
tdm_test(trainer_test SOURCES trainer_test.cc
  LIBS tdm_apps tdm_actor_mujoco tdm_proto LABELS learning TIMEOUT 300)
target_compile_definitions(trainer_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
tdm_test(trainer_checkpoint_test SOURCES trainer_checkpoint_test.cc
  LIBS tdm_apps tdm_actor_mujoco tdm_proto LABELS learning TIMEOUT 300)
target_compile_definitions(trainer_checkpoint_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
