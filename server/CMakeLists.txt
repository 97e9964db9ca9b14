# server/: the gRPC servers. They depend on core/ and proto/; core/ never
# depends on them.

# The recognition service as a library (translation proto <-> core, the
# database loader, metrics), so tests can link it.
add_library(vantage_recognition_service status_mapping.cpp proto_convert.cpp database_loader.cpp metrics.cpp
            recognition_service.cpp server_startup.cpp)
target_link_libraries(vantage_recognition_service
  PUBLIC vantage_recognition vantage_proto gRPC::grpc++
  PRIVATE prometheus-cpp::pull spdlog::spdlog nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(vantage-recognition recognition_main.cpp)
target_link_libraries(vantage-recognition PRIVATE vantage_recognition_service gRPC::grpc++_reflection
                      CLI11::CLI11 spdlog::spdlog)
install(TARGETS vantage-recognition RUNTIME DESTINATION bin)

# The session service (active recognition sessions over core/active).
add_library(vantage_session_service session_service.cpp)
target_link_libraries(vantage_session_service
  PUBLIC vantage_recognition_service vantage_active vantage_proto gRPC::grpc++
  PRIVATE spdlog::spdlog)

add_executable(vantage-session session_main.cpp)
target_link_libraries(vantage-session PRIVATE vantage_session_service gRPC::grpc++_reflection
                      CLI11::CLI11 spdlog::spdlog)
install(TARGETS vantage-session RUNTIME DESTINATION bin)
