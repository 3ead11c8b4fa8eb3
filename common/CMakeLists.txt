add_library(tdm_common)
target_sources(tdm_common PRIVATE
  status.cc
  log.cc
  rng.cc
  env_spec.cc
  gemm.cc
  mlp.cc
  adam.cc
  worker_thread.cc
  bus.cc
  drop_counters.cc
  stop_signal.cc
)
target_include_directories(tdm_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_common
  PUBLIC Eigen3::Eigen spdlog::spdlog Threads::Threads
  PRIVATE tdm_warnings)
