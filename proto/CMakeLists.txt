# The public API (package vantage.v1). Compiled into vantage_proto (messages
# and gRPC stubs); the servers and clients link it, core/ never does.
find_package(Protobuf REQUIRED)
find_program(GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
set(VANTAGE_PROTO_FILES ${CMAKE_CURRENT_SOURCE_DIR}/vantage/v1/common.proto
                        ${CMAKE_CURRENT_SOURCE_DIR}/vantage/v1/recognition.proto
                        ${CMAKE_CURRENT_SOURCE_DIR}/vantage/v1/session.proto)
# Files that define services (they get gRPC stubs too).
set(VANTAGE_GRPC_PROTO_FILES ${CMAKE_CURRENT_SOURCE_DIR}/vantage/v1/recognition.proto
                             ${CMAKE_CURRENT_SOURCE_DIR}/vantage/v1/session.proto)
# The standard health-checking protocol (Debian package grpc-proto), for the
# clients' WaitForServing; the servers use gRPC's built-in health service.
find_path(GRPC_PROTO_DIR grpc/health/v1/health.proto PATHS /usr/share/grpc-proto REQUIRED)
set(_gen ${CMAKE_CURRENT_BINARY_DIR})

# vantage_proto_generate(OUT_SRCS PROTO_ROOT PROTO... [GRPC]) adds the protoc
# commands for the given files and returns the generated sources.
function(vantage_proto_generate out_var root)
  cmake_parse_arguments(G "GRPC" "" "" ${ARGN})
  set(srcs "")
  foreach(p ${G_UNPARSED_ARGUMENTS})
    file(RELATIVE_PATH rel ${root} ${p})
    string(REGEX REPLACE "\\.proto$" "" stem ${rel})
    set(outs ${_gen}/${stem}.pb.cc ${_gen}/${stem}.pb.h)
    set(args --cpp_out=${_gen})
    set(deps ${p} protobuf::protoc)
    if(G_GRPC)
      list(APPEND outs ${_gen}/${stem}.grpc.pb.cc ${_gen}/${stem}.grpc.pb.h)
      list(APPEND args --grpc_out=${_gen} --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN})
    endif()
    add_custom_command(OUTPUT ${outs}
      COMMAND protobuf::protoc --proto_path=${root} ${args} ${p}
      DEPENDS ${deps}
      COMMENT "protoc ${rel}")
    list(APPEND srcs ${_gen}/${stem}.pb.cc)
    if(G_GRPC)
      list(APPEND srcs ${_gen}/${stem}.grpc.pb.cc)
    endif()
  endforeach()
  set(${out_var} ${srcs} PARENT_SCOPE)
endfunction()

set(_msg_only ${VANTAGE_PROTO_FILES})
list(REMOVE_ITEM _msg_only ${VANTAGE_GRPC_PROTO_FILES})
vantage_proto_generate(_msg_srcs ${CMAKE_CURRENT_SOURCE_DIR} ${_msg_only})
vantage_proto_generate(_grpc_srcs ${CMAKE_CURRENT_SOURCE_DIR} ${VANTAGE_GRPC_PROTO_FILES} GRPC)
add_library(vantage_proto ${_msg_srcs} ${_grpc_srcs} grpc_code_name.cpp)
target_include_directories(vantage_proto PUBLIC ${_gen} ${PROJECT_SOURCE_DIR})
target_link_libraries(vantage_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to lint.
set_source_files_properties(${_msg_srcs} ${_grpc_srcs} PROPERTIES COMPILE_OPTIONS "-w")

vantage_proto_generate(_health_srcs ${GRPC_PROTO_DIR} ${GRPC_PROTO_DIR}/grpc/health/v1/health.proto GRPC)
add_library(vantage_health_proto ${_health_srcs})
target_include_directories(vantage_health_proto PUBLIC ${_gen})
target_link_libraries(vantage_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_source_files_properties(${_health_srcs} PROPERTIES COMPILE_OPTIONS "-w")

# Python stubs for the example client (tests/python), generated into
# ${CMAKE_BINARY_DIR}/python with Debian's /usr/bin/python3 -m grpc_tools.protoc.
set(VANTAGE_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with grpcio and grpc_tools (Debian's)")
execute_process(COMMAND ${VANTAGE_PYTHON} -c "import grpc, grpc_tools.protoc"
                RESULT_VARIABLE _py_ok OUTPUT_QUIET ERROR_QUIET)
if(_py_ok EQUAL 0)
  set(_py_out ${CMAKE_BINARY_DIR}/python)
  set(_py_stamp ${_py_out}/.stubs-stamp)
  add_custom_command(OUTPUT ${_py_stamp}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_py_out}
    COMMAND ${VANTAGE_PYTHON} -m grpc_tools.protoc -I${CMAKE_CURRENT_SOURCE_DIR}
            --python_out=${_py_out} --grpc_python_out=${_py_out} ${VANTAGE_PROTO_FILES}
    # health.proto as a top-level module (health_pb2): a generated "grpc"
    # package would clash with grpcio's own.
    COMMAND ${VANTAGE_PYTHON} -m grpc_tools.protoc -I${GRPC_PROTO_DIR}/grpc/health/v1
            --python_out=${_py_out} --grpc_python_out=${_py_out} ${GRPC_PROTO_DIR}/grpc/health/v1/health.proto
    COMMAND ${CMAKE_COMMAND} -E touch ${_py_stamp}
    DEPENDS ${VANTAGE_PROTO_FILES}
    COMMENT "grpc_tools.protoc: Python stubs into ${_py_out}")
  add_custom_target(vantage_python_stubs ALL DEPENDS ${_py_stamp})
  set(VANTAGE_PYTHON_STUBS ${_py_out} CACHE INTERNAL "Generated Python stubs")
else()
  message(STATUS "vantage: ${VANTAGE_PYTHON} lacks grpcio/grpc_tools; no Python stubs, no Python client test")
  set(VANTAGE_PYTHON_STUBS "" CACHE INTERNAL "Generated Python stubs")
endif()
