# tdm_learner_run: one training run (training_run.h) and what ties it to files (checkpoints,
# replay snapshots, progress, the run folder) and to evaluation; the only learner target
# allowed to see protobuf. tdm-train and the learner node both drive it.
add_library(tdm_learner_run)
target_sources(tdm_learner_run PRIVATE
  atomic_file.cc
  checkpoint_io.cc
  eval_controller.cc
  progress.cc
  replay_snapshot.cc
  run_folder.cc
  run_learner.cc
  training_run.cc
)
target_include_directories(tdm_learner_run PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_learner_run
  PUBLIC tdm_learner tdm_actor tdm_planner
  PRIVATE tdm_wire tdm_proto tdm_warnings)
