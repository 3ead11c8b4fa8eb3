tdm_test(codec_test SOURCES codec_test.cc LIBS tdm_wire)
tdm_test(codec_fields_test SOURCES codec_fields_test.cc LIBS tdm_wire)
tdm_test(weights_test SOURCES weights_test.cc LIBS tdm_wire)
tdm_test(lcm_bus_test SOURCES lcm_bus_test.cc LIBS tdm_wire)
# udpm on loopback (ttl=0): skips, saying why, when the host has no multicast route
tdm_test(lcm_bus_udpm_test SOURCES lcm_bus_udpm_test.cc LIBS tdm_wire)
tdm_test(auth_bus_test SOURCES auth_bus_test.cc LIBS tdm_wire PkgConfig::SODIUM)
tdm_test(typed_subscribe_test SOURCES typed_subscribe_test.cc LIBS tdm_wire)
