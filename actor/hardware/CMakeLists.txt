# tdm_actor_hardware: the hardware bridge Env and the MuJoCo stand-in robot driver, over the
# robot protocol in lcmtypes/ (lcmt_robot_command / _status / _estop).
add_library(tdm_actor_hardware)
target_sources(tdm_actor_hardware PRIVATE
  estop_latch.cc
  hardware_bridge_env.cc
  robot_model.cc
  robot_sim.cc
)
target_include_directories(tdm_actor_hardware PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_actor_hardware PUBLIC tdm_actor tdm_actor_mujoco tdm_wire PRIVATE tdm_warnings)

