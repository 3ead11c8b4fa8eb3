# tdm_proto: config file schema (config.proto) and its reader/validator (config_io).
# The only library besides node targets that links protobuf.

# generate common/proto/config.pb.{h,cc} under the build tree, so includes read
# "common/proto/config.pb.h"
set(TDM_PROTO_GEN_DIR ${PROJECT_BINARY_DIR}/gen)
set(TDM_PROTO_FILES common/proto/config.proto common/proto/checkpoint.proto)
set(TDM_PROTO_SRCS)
set(TDM_PROTO_HDRS)
foreach(proto_file ${TDM_PROTO_FILES})
  get_filename_component(proto_dir ${proto_file} DIRECTORY)
  get_filename_component(proto_name ${proto_file} NAME_WE)
  set(gen_cc ${TDM_PROTO_GEN_DIR}/${proto_dir}/${proto_name}.pb.cc)
  set(gen_h ${TDM_PROTO_GEN_DIR}/${proto_dir}/${proto_name}.pb.h)
  add_custom_command(
    OUTPUT ${gen_cc} ${gen_h}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${TDM_PROTO_GEN_DIR}
    COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR} --cpp_out=${TDM_PROTO_GEN_DIR}
            ${PROJECT_SOURCE_DIR}/${proto_file}
    DEPENDS ${PROJECT_SOURCE_DIR}/${proto_file} protobuf::protoc
    COMMENT "protoc ${proto_file}"
    VERBATIM)
  list(APPEND TDM_PROTO_SRCS ${gen_cc})
  list(APPEND TDM_PROTO_HDRS ${gen_h})
endforeach()

# generated code: compiled without our warning flags; its headers are SYSTEM for our code
add_library(tdm_proto_generated OBJECT ${TDM_PROTO_SRCS} ${TDM_PROTO_HDRS})
target_include_directories(tdm_proto_generated SYSTEM PUBLIC ${TDM_PROTO_GEN_DIR})
target_link_libraries(tdm_proto_generated PUBLIC protobuf::libprotobuf)

add_library(tdm_proto)
target_sources(tdm_proto PRIVATE config_io.cc config_text.cc config_overrides.cc config_archive.cc
                                 config_validate.cc cli.cc)
target_include_directories(tdm_proto PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tdm_proto
  PUBLIC tdm_common tdm_proto_generated protobuf::libprotobuf
  PRIVATE tdm_warnings)
