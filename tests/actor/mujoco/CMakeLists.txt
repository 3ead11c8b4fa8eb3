tdm_test(mujoco_env_test SOURCES mujoco_env_test.cc LIBS tdm_actor_mujoco)
tdm_test(mujoco_tasks_test SOURCES mujoco_tasks_test.cc LIBS tdm_actor_mujoco)
tdm_test(locomotion_tasks_test SOURCES locomotion_tasks_test.cc LIBS tdm_actor_mujoco)
tdm_test(task_physics_test SOURCES task_physics_test.cc LIBS tdm_actor_mujoco TIMEOUT 300)
