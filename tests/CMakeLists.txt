# End-to-end tests of the programs (unit tests live beside the code in core/).
add_test(NAME cli_end_to_end
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:vantage> ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 300)
