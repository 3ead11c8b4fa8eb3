add_library(tdm_actor)
target_sources(tdm_actor PRIVATE
  env.cc
  exploration.cc
  policy.cc
  rollout.cc
)
target_include_directories(tdm_actor PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)
target_link_libraries(tdm_actor PUBLIC tdm_common PRIVATE tdm_warnings)
