add_executable(vantage vantage_main.cpp commands_objects.cpp commands_scene.cpp)
target_link_libraries(vantage PRIVATE vantage_sim CLI11::CLI11 spdlog::spdlog)
install(TARGETS vantage RUNTIME DESTINATION bin)
