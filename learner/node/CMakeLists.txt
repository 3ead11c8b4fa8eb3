# tdm_learner_node: the learner of a distributed run and what ties it to files (checkpoints,
# replay snapshots, progress, evaluation); the only learner target allowed to see protobuf.
add_library(tdm_learner_node)
target_sources(tdm_learner_node PRIVATE
  checkpoint_io.cc
  atomic_file.cc
  progress.cc
  run_folder.cc
  learner_node.cc
  episode_assembler.cc
  replay_snapshot.cc
  eval_controller.cc
)
target_include_directories(tdm_learner_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_learner_node
  PUBLIC tdm_learner tdm_actor tdm_planner tdm_wire
  PRIVATE tdm_proto tdm_warnings)
