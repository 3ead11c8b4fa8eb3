# apps: where the components are assembled into programs, above learner, actor and planner
# (nothing below includes apps/). Every tdm binary's main is here, and so are the three
# assemblies more than one program shares:
#   trainer      deterministic single-process training (tdm-train, the Python package's tests)
#   embedded     learner and actors in one process over memq:// (tdm-run)
#   trained_run  a finished run folder loaded back (tdm-eval, the Python package)
#   video_writer frames into a video file through ffmpeg (tdm-eval --video)
add_library(tdm_apps)
target_sources(tdm_apps PRIVATE trainer.cc embedded.cc trained_run.cc video_writer.cc)
target_include_directories(tdm_apps PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_apps
  PUBLIC tdm_learner_node tdm_actor tdm_actor_node tdm_planner tdm_wire
  PRIVATE tdm_proto tdm_actor_mujoco tdm_warnings)

# tdm_run: libtdm_run.so, the installed C++ interface to a trained run (run_reader.h). Only
# tdm::run's symbols leave it; everything it is built from stays inside.
add_library(tdm_run SHARED run_reader.cc)
target_include_directories(tdm_run PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/apps>
                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tdm_run PRIVATE tdm_apps tdm_actor_mujoco tdm_proto tdm_warnings)
target_link_options(tdm_run PRIVATE "-Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/run_reader.map"
                    "-Wl,--exclude-libs,ALL")
set_target_properties(tdm_run PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                      LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/run_reader.map)

function(tdm_app name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} tdm_warnings)
endfunction()

tdm_app(tdm-train tdm_train_main.cc tdm_apps tdm_actor_mujoco tdm_proto)
tdm_app(tdm-run tdm_run_main.cc tdm_apps tdm_planner_node tdm_actor_node tdm_actor_hardware tdm_actor_mujoco
        tdm_proto tdm_wire)
tdm_app(tdm-eval tdm_eval_main.cc tdm_apps tdm_planner tdm_actor_mujoco tdm_proto)
tdm_app(tdm-learner tdm_learner_main.cc tdm_learner_node tdm_actor_mujoco tdm_proto tdm_wire)
tdm_app(tdm-actor tdm_actor_main.cc tdm_actor_node tdm_actor_hardware tdm_actor_mujoco tdm_proto tdm_wire)
tdm_app(tdm-planner tdm_planner_main.cc tdm_planner_node tdm_actor_mujoco tdm_proto)
tdm_app(tdm-robot-sim tdm_robot_sim_main.cc tdm_actor_hardware tdm_proto tdm_wire)
tdm_app(tdm-estop tdm_estop_main.cc tdm_wire tdm_proto)
tdm_app(tdm-keygen tdm_keygen_main.cc tdm_wire tdm_proto)
tdm_app(tdm-monitor tdm_monitor_main.cc tdm_wire tdm_proto)
