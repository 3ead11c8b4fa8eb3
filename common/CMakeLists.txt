add_library(tdm_common)
# the elementwise loops (elementwise_loops.h), compiled once per ISA: without FP traps GCC may
# evaluate both sides of their selects, so the loops with a branch vectorise (we never enable
# FP exceptions); without contraction every copy rounds alike and the three agree bit for bit
set(TDM_ELEMENTWISE_FLAGS -fno-trapping-math -ffp-contract=off)
target_sources(tdm_common PRIVATE
  status.cc
  log.cc
  rng.cc
  env_spec.cc
  gemm.cc
  elementwise.cc
  elementwise_generic.cc
  mlp.cc
  adam.cc
  worker_thread.cc
  bus.cc
  drop_counters.cc
  stop_signal.cc
  config_checks.cc
)
set_source_files_properties(elementwise_generic.cc PROPERTIES COMPILE_OPTIONS "${TDM_ELEMENTWISE_FLAGS}")
if(TDM_X86)
  target_sources(tdm_common PRIVATE gemm_avx2.cc gemm_avx512.cc elementwise_avx2.cc elementwise_avx512.cc)
  set_source_files_properties(gemm_avx2.cc PROPERTIES COMPILE_OPTIONS "${TDM_AVX2_FLAGS}")
  set_source_files_properties(gemm_avx512.cc PROPERTIES COMPILE_OPTIONS "${TDM_AVX512_FLAGS}")
  set_source_files_properties(elementwise_avx2.cc PROPERTIES
    COMPILE_OPTIONS "${TDM_AVX2_FLAGS};${TDM_ELEMENTWISE_FLAGS}")
  set_source_files_properties(elementwise_avx512.cc PROPERTIES
    COMPILE_OPTIONS "${TDM_AVX512_FLAGS};${TDM_ELEMENTWISE_FLAGS}")
  target_compile_definitions(tdm_common PRIVATE TDM_GEMM_X86_KERNELS)
endif()
target_include_directories(tdm_common PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)
target_link_libraries(tdm_common
  PUBLIC Eigen3::Eigen spdlog::spdlog Threads::Threads
  PRIVATE tdm_warnings)
