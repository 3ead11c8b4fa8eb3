# tdm_actor_node: an actor of a distributed run (Bus + codec around the rollout loop).
add_library(tdm_actor_node)
target_sources(tdm_actor_node PRIVATE actor_node.cc remote_planner.cc)
target_include_directories(tdm_actor_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_actor_node PUBLIC tdm_actor tdm_wire PRIVATE tdm_warnings)

add_executable(tdm-actor tdm_actor_main.cc)
target_link_libraries(tdm-actor PRIVATE tdm_actor_node tdm_actor_hardware tdm_actor_mujoco tdm_proto tdm_wire tdm_warnings)
