# Integration test of vantage-recognition: the server binary as a subprocess
# on loopback, driven through the C++ client library. One ctest test (the
# cases share one server and run in order).
add_executable(recognition_server_test recognition_server_test.cpp)
target_link_libraries(recognition_server_test PRIVATE vantage_recognition_client vantage_sim nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main)
add_dependencies(recognition_server_test vantage-recognition)
add_test(NAME recognition_server COMMAND recognition_server_test)
set_tests_properties(recognition_server PROPERTIES TIMEOUT 900
                     ENVIRONMENT "VANTAGE_RECOGNITION_SERVER=$<TARGET_FILE:vantage-recognition>")

vantage_test(status_mapping_test SOURCES status_mapping_test.cpp LIBS vantage_recognition_service)

# Integration test of vantage-session with vantage-recognition: both binaries
# as subprocesses on loopback, a whole active episode on a simulated scene.
add_executable(session_server_test session_server_test.cpp)
target_link_libraries(session_server_test PRIVATE vantage_session_client vantage_demo_world vantage_interactive vantage_sim nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main)
add_dependencies(session_server_test vantage-recognition vantage-session)
add_test(NAME session_server COMMAND session_server_test)
set_tests_properties(session_server PROPERTIES TIMEOUT 600
                     ENVIRONMENT "VANTAGE_RECOGNITION_SERVER=$<TARGET_FILE:vantage-recognition>;VANTAGE_SESSION_SERVER=$<TARGET_FILE:vantage-session>")

# The session registry over the memory and SQLite stores, with a test mode
# (no servers, no models): expiry on an injected clock, restarts, replicas.
find_package(SQLite3 REQUIRED)
vantage_test(session_registry_test SOURCES session_registry_test.cpp LIBS vantage_session_registry SQLite::SQLite3)

# The solved-policy cache's bounds on disk (no models, no servers).
vantage_test(planning_cache_test SOURCES planning_cache_test.cpp LIBS vantage_session_service)
