# server/: the gRPC servers. They depend on core/ and proto/; core/ never
# depends on them.

# What both servers share (translation proto <-> core, the database loader,
# metrics, the RPC scope, the server lifecycle) and the recognition service,
# as a library so tests can link it.
add_library(vantage_recognition_service status_mapping.cpp proto_convert.cpp database_loader.cpp metrics.cpp
            rpc_scope.cpp server_runner.cpp recognition_service.cpp server_startup.cpp)
target_link_libraries(vantage_recognition_service
  PUBLIC vantage_recognition vantage_proto gRPC::grpc++
  PRIVATE gRPC::grpc++_reflection prometheus-cpp::pull spdlog::spdlog nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(vantage-recognition recognition_main.cpp)
target_link_libraries(vantage-recognition PRIVATE vantage_recognition_service CLI11::CLI11 spdlog::spdlog)
install(TARGETS vantage-recognition RUNTIME DESTINATION bin)

# Where sessions are kept (SQLite or memory); no gRPC.
find_package(SQLite3 REQUIRED)
add_library(vantage_session_store session_store.cpp sqlite_session_store.cpp)
target_link_libraries(vantage_session_store PUBLIC vantage_common PRIVATE SQLite::SQLite3)

# The registry of live sessions over the store, and the session interface
# (session_mode.h) each mode implements; no core capability, no gRPC server.
add_library(vantage_session_registry session_registry.cpp session_mode.cpp)
target_link_libraries(vantage_session_registry PUBLIC vantage_session_store vantage_common vantage_proto)

# The session service: per-mode sessions (active_mode, interactive_mode), the
# shared planning models, the remote classifier, the RPCs.
add_library(vantage_session_service session_service.cpp view_input.cpp active_mode.cpp interactive_mode.cpp
            planning_cache.cpp remote_classifier.cpp)
target_link_libraries(vantage_session_service
  PUBLIC vantage_session_registry vantage_recognition_service vantage_session_store vantage_active vantage_interactive
         vantage_proto gRPC::grpc++
  PRIVATE spdlog::spdlog)

add_executable(vantage-session session_main.cpp)
target_link_libraries(vantage-session PRIVATE vantage_session_service CLI11::CLI11 spdlog::spdlog)
install(TARGETS vantage-session RUNTIME DESTINATION bin)
