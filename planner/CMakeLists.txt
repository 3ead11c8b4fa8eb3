add_library(tdm_planner)
target_sources(tdm_planner PRIVATE
  cem.cc
  bf16_gemm.cc
  tdm_evaluator.cc
  dynamics_model.cc
  planner.cc
  planning_controller.cc
)
if(TDM_X86)
  target_sources(tdm_planner PRIVATE bf16_gemm_avx512.cc)
  set_source_files_properties(bf16_gemm_avx512.cc PROPERTIES COMPILE_OPTIONS "${TDM_AVX512BF16_FLAGS}")
  target_compile_definitions(tdm_planner PRIVATE TDM_BF16_KERNEL)
endif()
target_include_directories(tdm_planner PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/tdm>)
target_link_libraries(tdm_planner PUBLIC tdm_common PRIVATE tdm_warnings)
