tdm_test(exploration_test SOURCES exploration_test.cc LIBS tdm_actor)
tdm_test(rollout_test SOURCES rollout_test.cc LIBS tdm_actor)

add_subdirectory(mujoco)
add_subdirectory(hardware)
