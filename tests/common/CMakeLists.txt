tdm_test(status_test SOURCES status_test.cc LIBS tdm_common)
tdm_test(rng_test SOURCES rng_test.cc LIBS tdm_common)

add_subdirectory(proto)
tdm_test(mlp_test SOURCES mlp_test.cc LIBS tdm_common)
tdm_test(elementwise_test SOURCES elementwise_test.cc LIBS tdm_common)
tdm_test(gemm_test SOURCES gemm_test.cc LIBS tdm_common)
tdm_test(drop_counters_test SOURCES drop_counters_test.cc LIBS tdm_common)
