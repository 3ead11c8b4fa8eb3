# tdm_actor_node: an actor of a distributed run (Bus + codec around the rollout loop).
add_library(tdm_actor_node)
target_sources(tdm_actor_node PRIVATE actor_node.cc remote_planner.cc)
target_include_directories(tdm_actor_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_actor_node PUBLIC tdm_actor tdm_wire PRIVATE tdm_warnings)
