# learning/: learned greedy policies of dissertation sec. 6.3.1 — the 2D grid
# world with an occluded H, inverse-distance-transform template features, a
# structured max-margin learner (eq. 6.2), expert / heuristic / learned /
# random policies and DAgger-style training. Eigen and core/common only.
add_library(vantage_learning grid_world.cpp features.cpp max_margin.cpp weights_io.cpp policies.cpp training.cpp)
target_link_libraries(vantage_learning PUBLIC vantage_common Eigen3::Eigen)

if(VANTAGE_BUILD_TESTS)
  vantage_test(learning_test SOURCES test/learning_test.cpp LIBS vantage_learning)
endif()
