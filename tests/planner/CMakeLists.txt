tdm_test(cem_test SOURCES cem_test.cc LIBS tdm_planner)
tdm_test(tdm_evaluator_test SOURCES tdm_evaluator_test.cc LIBS tdm_planner)
tdm_test(planner_test SOURCES planner_test.cc LIBS tdm_planner tdm_actor)
tdm_test(planner_node_test SOURCES planner_node_test.cc LIBS tdm_planner_node)
