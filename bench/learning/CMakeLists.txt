# bench_learning: Table 6.1 (learned greedy policy vs greedy heuristic), see docs/learned-policies.md.
add_executable(bench_learning bench_learning.cpp)
target_link_libraries(bench_learning PRIVATE vantage_learning vantage_bench_util CLI11::CLI11)
