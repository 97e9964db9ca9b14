vantage_test(recognition_test SOURCES vp_tree_test.cpp pipeline_parts_test.cpp radius_grid_test.cpp range_denoise_test.cpp pose_alternatives_test.cpp symmetry_test.cpp LIBS vantage_recognition)
# One process for the whole suite: its tests share a database trained once.
add_executable(recognizer_test recognizer_test.cpp)
target_link_libraries(recognizer_test PRIVATE vantage_recognition vantage_sim GTest::gtest GTest::gtest_main)
add_test(NAME recognizer_test COMMAND recognizer_test)
set_tests_properties(recognizer_test PROPERTIES TIMEOUT 900)
