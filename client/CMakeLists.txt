# The C++ client libraries of the servers: the gRPC API only (no core/, no
# PCL), for robot controllers and the CLI.
add_library(vantage_recognition_client recognition_client.cpp)
target_link_libraries(vantage_recognition_client PUBLIC vantage_proto gRPC::grpc++ PRIVATE vantage_health_proto)
target_include_directories(vantage_recognition_client PUBLIC ${PROJECT_SOURCE_DIR})

add_library(vantage_session_client session_client.cpp)
target_link_libraries(vantage_session_client PUBLIC vantage_recognition_client vantage_proto gRPC::grpc++)

# The simulated world of `vantage active-demo` (core/sim), shared with the tests.
add_library(vantage_demo_world active_demo_world.cpp)
target_link_libraries(vantage_demo_world PUBLIC vantage_sim)

# The `vantage` CLI. It links vantage_recognition for `vantage train` (PCL
# only through that library) and vantage_interactive for the ground-truth
# world of `vantage interactive-demo`, and talks to servers through the client
# libraries.
add_executable(vantage vantage_main.cpp commands_objects.cpp commands_scene.cpp commands_recognition.cpp
                       commands_active.cpp commands_interactive.cpp cloud_files.cpp proto_convert.cpp bop_csv.cpp)
target_link_libraries(vantage PRIVATE vantage_demo_world vantage_interactive vantage_sim vantage_recognition vantage_recognition_client vantage_session_client
                      CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS vantage RUNTIME DESTINATION bin)
