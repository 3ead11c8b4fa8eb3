add_library(tdm_planner_node)
target_sources(tdm_planner_node PRIVATE planner_node.cc)
target_include_directories(tdm_planner_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_planner_node PUBLIC tdm_planner tdm_wire tdm_common PRIVATE tdm_warnings)

add_executable(tdm-planner tdm_planner_main.cc)
target_link_libraries(tdm-planner PRIVATE tdm_planner_node tdm_actor_mujoco tdm_proto tdm_warnings)

