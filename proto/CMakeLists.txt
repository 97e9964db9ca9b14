# The public API (package vantage.v1). Compiled into vantage_proto; the servers
# and clients link it, core/ never does.
find_package(Protobuf REQUIRED)
set(VANTAGE_PROTO_FILES ${CMAKE_CURRENT_SOURCE_DIR}/vantage/v1/common.proto)
set(_gen ${CMAKE_CURRENT_BINARY_DIR})
set(_srcs "")
foreach(p ${VANTAGE_PROTO_FILES})
  get_filename_component(stem ${p} NAME_WE)
  set(cc ${_gen}/vantage/v1/${stem}.pb.cc)
  set(h ${_gen}/vantage/v1/${stem}.pb.h)
  add_custom_command(OUTPUT ${cc} ${h}
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${_gen} ${p}
    DEPENDS ${p} protobuf::protoc
    COMMENT "protoc ${stem}.proto")
  list(APPEND _srcs ${cc})
endforeach()
add_library(vantage_proto ${_srcs})
target_include_directories(vantage_proto PUBLIC ${_gen})
target_link_libraries(vantage_proto PUBLIC protobuf::libprotobuf)
