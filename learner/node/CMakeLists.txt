# tdm_learner_node: the learner of a distributed run: the wire side (episode assembly, rate
# limiting, weights, control, stats) around a TrainingRun (learner/run).
add_library(tdm_learner_node)
target_sources(tdm_learner_node PRIVATE
  learner_node.cc
  episode_assembler.cc
)
target_include_directories(tdm_learner_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_learner_node
  PUBLIC tdm_learner_run tdm_learner tdm_actor tdm_planner tdm_wire
  PRIVATE tdm_warnings)
