# tdm_learner_node: what ties the learner to files and tasks (checkpoints, the
# single-process trainer); the only learner target allowed to see protobuf and MuJoCo.
add_library(tdm_learner_node)
target_sources(tdm_learner_node PRIVATE
  checkpoint_io.cc
  trainer.cc
  progress.cc
  learner_node.cc
  episode_assembler.cc
  embedded.cc
  replay_snapshot.cc
  eval_controller.cc
  trained_run.cc
)
target_include_directories(tdm_learner_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_learner_node
  PUBLIC tdm_learner tdm_actor tdm_actor_node tdm_planner tdm_wire
  PRIVATE tdm_proto tdm_actor_mujoco tdm_warnings)

add_executable(tdm-train tdm_train_main.cc)
target_link_libraries(tdm-train PRIVATE tdm_learner_node tdm_actor_mujoco tdm_proto tdm_warnings)

add_executable(tdm-learner tdm_learner_main.cc)
target_link_libraries(tdm-learner PRIVATE tdm_learner_node tdm_actor_mujoco tdm_proto tdm_wire tdm_warnings)

add_executable(tdm-run tdm_run_main.cc)
target_link_libraries(tdm-run PRIVATE tdm_learner_node tdm_planner_node tdm_actor_node tdm_actor_hardware tdm_actor_mujoco tdm_proto tdm_wire tdm_warnings)

# tdm-eval: a trained run folder under every plan mode (it loads runs as the learner writes them,
# so it lives here, above the planner it drives)
add_executable(tdm-eval tdm_eval_main.cc)
target_link_libraries(tdm-eval PRIVATE tdm_learner_node tdm_planner tdm_actor_mujoco tdm_proto tdm_warnings)
