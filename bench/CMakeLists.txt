add_library(vantage_bench_util INTERFACE)
target_include_directories(vantage_bench_util INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vantage_bench_util INTERFACE nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(bench_render render/bench_render.cpp)
target_link_libraries(bench_render PRIVATE vantage_sim vantage_bench_util embree CLI11::CLI11)

add_executable(bench_recognition recognition/bench_recognition.cpp)
target_link_libraries(bench_recognition PRIVATE vantage_recognition vantage_sim vantage_bench_util CLI11::CLI11)

add_executable(bench_active active/bench_active.cpp)
target_link_libraries(bench_active PRIVATE vantage_active vantage_sim vantage_bench_util CLI11::CLI11)

add_executable(bench_pomdp pomdp/bench_pomdp.cpp)
target_link_libraries(bench_pomdp PRIVATE vantage_active vantage_bench_util CLI11::CLI11)

add_executable(bench_orientation orientation/bench_orientation.cpp)
target_link_libraries(bench_orientation PRIVATE vantage_active vantage_sim vantage_bench_util CLI11::CLI11)

add_executable(bench_observation_model active/bench_observation_model.cpp)
target_link_libraries(bench_observation_model PRIVATE vantage_active vantage_bench_util CLI11::CLI11)

# Table 6.1: learned greedy policies against the heuristic in the grid world.
add_subdirectory(learning)

# The benches' command lines: --help, an unknown flag and malformed values exit
# at once (no benchmark run, nothing written outside a temporary directory).
if(VANTAGE_BUILD_TESTS)
  add_test(NAME bench_flags
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_flags.sh $<TARGET_FILE:bench_render>
                   $<TARGET_FILE:bench_recognition> $<TARGET_FILE:bench_active> $<TARGET_FILE:bench_observation_model>
                   $<TARGET_FILE:bench_orientation> $<TARGET_FILE:bench_pomdp> $<TARGET_FILE:bench_learning>)
  set_tests_properties(bench_flags PROPERTIES TIMEOUT 60)
endif()

# Observe / NextBestView in the session service over the SQLite store and memory:.
add_executable(bench_session session/bench_session.cpp)
target_link_libraries(bench_session PRIVATE vantage_session_service vantage_sim vantage_bench_util CLI11::CLI11)

# Push rollouts per second (1 and 2 workers) against a bare Bullet loop; NextBestPush.
add_executable(bench_rollouts rollouts/bench_rollouts.cpp)
target_link_libraries(bench_rollouts PRIVATE vantage_interactive vantage_active vantage_bench_util CLI11::CLI11)

# Fig. 6.10: pose error per push, information gain against the heuristic and random pushes.
add_executable(bench_interactive interactive/bench_interactive.cpp)
target_link_libraries(bench_interactive PRIVATE vantage_interactive vantage_demo_world vantage_active vantage_bench_util CLI11::CLI11)
