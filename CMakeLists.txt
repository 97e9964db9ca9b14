cmake_minimum_required(VERSION 3.25)
project(vantage VERSION 0.1.0 LANGUAGES C CXX)

# ---------------------------------------------------------------------------
# Options
option(VANTAGE_BUILD_TESTS "Build the unit and integration tests" ON)
option(VANTAGE_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(VANTAGE_ASAN "Build with AddressSanitizer" OFF)
option(VANTAGE_UBSAN "Build with UndefinedBehaviorSanitizer" OFF)
option(VANTAGE_TSAN "Build with ThreadSanitizer" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

include(cmake/Toolchain.cmake)

# ---------------------------------------------------------------------------
# Dependencies (all from Debian 12 packages; see scripts/install-deps.sh)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(Bullet REQUIRED)          # CMake's module: float libraries
find_package(assimp REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)        # gRPC::grpc++, gRPC::grpc++_reflection (Debian: 1.51)
find_package(prometheus-cpp CONFIG REQUIRED)  # prometheus-cpp::pull (Debian: 1.0)
# PCL's features component drags in VTK, whose Debian config needs MPI: no VTK
# is linked, so disable the lookup.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features filters segmentation sample_consensus
             recognition)

if(VANTAGE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(proto)
add_subdirectory(core)      # unit tests live beside the code: core/<capability>/test/
add_subdirectory(server)    # gRPC servers: depend on core/ and proto/
add_subdirectory(client)
if(VANTAGE_BUILD_TESTS)
  add_subdirectory(tests)   # integration and end-to-end tests
endif()
if(VANTAGE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
