add_library(tdm_learner)
target_sources(tdm_learner PRIVATE
  replay_buffer.cc
  relabel.cc
  tdm_targets.cc
  tdm_learner.cc
  dynamics_learner.cc
  rate_limiter.cc
)
target_include_directories(tdm_learner PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)
target_link_libraries(tdm_learner PUBLIC tdm_common PRIVATE tdm_warnings)
