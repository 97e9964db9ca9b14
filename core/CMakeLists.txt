# core/: the algorithms. No gRPC here. One library per capability; folders
# depend one way: common <- geometry <- mesh <- render <- sim.
# PCL, Embree and Bullet appear only in .cpp files (PRIVATE links).

add_library(vantage_common common/status.cpp)
target_include_directories(vantage_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vantage_common PUBLIC Threads::Threads)

add_library(vantage_geometry geometry/pose.cpp geometry/camera.cpp geometry/view_sphere.cpp)
target_link_libraries(vantage_geometry PUBLIC vantage_common Eigen3::Eigen)

add_library(vantage_mesh mesh/mesh.cpp mesh/primitives.cpp mesh/object_database.cpp mesh/builtin_objects.cpp
                         mesh/mesh_io.cpp)
target_link_libraries(vantage_mesh PUBLIC vantage_geometry PRIVATE assimp::assimp)

add_library(vantage_render render/depth_image.cpp render/renderer.cpp render/noise.cpp render/image_io.cpp render/draw.cpp)
target_link_libraries(vantage_render PUBLIC vantage_mesh PRIVATE embree PNG::PNG)

add_library(vantage_sim sim/scene.cpp sim/physics_world.cpp sim/scene_generator.cpp sim/scene_renderer.cpp
                        sim/convex_hull.cpp)
target_include_directories(vantage_sim PRIVATE ${BULLET_INCLUDE_DIRS})
target_link_libraries(vantage_sim PUBLIC vantage_render PRIVATE ${BULLET_LIBRARIES} nlohmann_json::nlohmann_json)

# PCL only inside these .cpp files; no AVX flags anywhere (PCL is built for generic x86-64).
add_library(vantage_recognition recognition/features.cpp recognition/segmentation.cpp recognition/grouping.cpp
            recognition/point_index.cpp recognition/radius_grid.cpp recognition/range_denoise.cpp recognition/icp.cpp recognition/vp_tree.cpp recognition/templates.cpp
            recognition/recognition_database.cpp recognition/verification.cpp recognition/pose_alternatives.cpp
            recognition/recognizer.cpp recognition/symmetry.cpp)
target_include_directories(vantage_recognition SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(vantage_recognition PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(vantage_recognition PUBLIC vantage_render PRIVATE ${PCL_LIBRARIES})

# active/: discrete POMDP model, point-based solver and .pomdp/.policy IO.
add_library(vantage_pomdp active/pomdp.cpp active/pomdp_solver.cpp active/pomdp_io.cpp)
target_link_libraries(vantage_pomdp PUBLIC vantage_common)

# Active recognition (ch. 5): hypotheses, observation model, beliefs, view policies,
# the active POMDP and the multi-object loop of Algorithm 1.
add_library(vantage_active active/hypotheses.cpp active/occlusion.cpp active/planning_views.cpp active/belief.cpp
            active/observation_model.cpp active/policies.cpp active/active_pomdp.cpp active/active_session.cpp
            active/detector_sensor.cpp active/scene_observation.cpp)
target_link_libraries(vantage_active PUBLIC vantage_recognition vantage_pomdp)

# interactive/: the particle filter, rollouts and push planning (ch. 6.4); its own CMakeLists.
add_subdirectory(interactive)

# learning/: max-margin greedy policies in a 2D grid world (ch. 6.3); its own CMakeLists.
add_subdirectory(learning)

if(VANTAGE_BUILD_TESTS)
  add_subdirectory(geometry/test)
  add_subdirectory(mesh/test)
  add_subdirectory(render/test)
  add_subdirectory(sim/test)
  add_subdirectory(recognition/test)
  add_subdirectory(active/test)
endif()
