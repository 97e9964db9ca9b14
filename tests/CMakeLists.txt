# End-to-end tests of the programs (unit tests live beside the code in core/).
add_test(NAME cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:vantage> ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 300)
# `vantage active-demo` against vantage-recognition and vantage-session on loopback.
add_test(NAME cli_active_demo
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/active_demo_test.sh $<TARGET_FILE:vantage>
                 $<TARGET_FILE:vantage-recognition> $<TARGET_FILE:vantage-session> ${CMAKE_CURRENT_BINARY_DIR}/active_demo_out)
set_tests_properties(cli_active_demo PROPERTIES TIMEOUT 600)
# `vantage interactive-demo` (3 pushes) against vantage-recognition and vantage-session on loopback.
add_test(NAME cli_interactive_demo
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/interactive_demo_test.sh $<TARGET_FILE:vantage>
                 $<TARGET_FILE:vantage-recognition> $<TARGET_FILE:vantage-session> ${CMAKE_CURRENT_BINARY_DIR}/interactive_demo_out)
set_tests_properties(cli_interactive_demo PROPERTIES TIMEOUT 600)

# deploy/: every YAML and JSON file parses and agrees with the server sources
# (ports, metric names); static, no network.
add_test(NAME deploy_files COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy/check_deploy.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_files PROPERTIES TIMEOUT 60)

# The recognition server and its C++ client library (loopback, OS-chosen ports).
add_subdirectory(server)

# The Python example client against a server, compared with the C++ CLI.
if(VANTAGE_PYTHON_STUBS)
  add_test(NAME python_client
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/python_client_test.sh $<TARGET_FILE:vantage>
                   $<TARGET_FILE:vantage-recognition> ${VANTAGE_PYTHON_STUBS} ${CMAKE_CURRENT_BINARY_DIR}/python_out)
  set_tests_properties(python_client PROPERTIES TIMEOUT 600)
endif()
