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
  config_checks.cc
)
if(TDM_X86)
  target_sources(tdm_common PRIVATE gemm_avx2.cc gemm_avx512.cc)
  set_source_files_properties(gemm_avx2.cc PROPERTIES COMPILE_OPTIONS "${TDM_AVX2_FLAGS}")
  set_source_files_properties(gemm_avx512.cc PROPERTIES COMPILE_OPTIONS "${TDM_AVX512_FLAGS}")
  target_compile_definitions(tdm_common PRIVATE TDM_GEMM_X86_KERNELS)
endif()
target_include_directories(tdm_common PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)
target_link_libraries(tdm_common
  PUBLIC Eigen3::Eigen spdlog::spdlog Threads::Threads
  PRIVATE tdm_warnings)
