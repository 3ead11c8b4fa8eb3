tdm_test(replay_buffer_test SOURCES replay_buffer_test.cc LIBS tdm_learner)
tdm_test(relabel_test SOURCES relabel_test.cc LIBS tdm_learner)
tdm_test(tdm_targets_test SOURCES tdm_targets_test.cc LIBS tdm_learner)
tdm_test(tdm_learner_test SOURCES tdm_learner_test.cc LIBS tdm_learner)
