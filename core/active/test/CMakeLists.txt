vantage_test(active_test SOURCES active_test.cpp LIBS vantage_active)
# One process: its tests share a small database and nominal model built once.
add_executable(observation_model_test observation_model_test.cpp)
target_link_libraries(observation_model_test PRIVATE vantage_active GTest::gtest GTest::gtest_main)
add_test(NAME observation_model_test COMMAND observation_model_test)
set_tests_properties(observation_model_test PROPERTIES TIMEOUT 900)
vantage_test(pomdp_test SOURCES pomdp_test.cpp LIBS vantage_pomdp)
