tdm_test(config_io_test SOURCES config_io_test.cc LIBS tdm_proto)
# the deploy configs are loaded from the source tree
target_compile_definitions(config_io_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
tdm_test(config_defaults_test SOURCES config_defaults_test.cc LIBS tdm_proto)
target_compile_definitions(config_defaults_test PRIVATE TDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
