add_library(tdm_planner)
target_sources(tdm_planner PRIVATE
  cem.cc
  bf16_gemm.cc
  tdm_evaluator.cc
  dynamics_model.cc
  planner.cc
  planning_controller.cc
)
target_include_directories(tdm_planner PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_planner PUBLIC tdm_common PRIVATE tdm_warnings)
