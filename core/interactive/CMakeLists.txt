# interactive/: interactive recognition (dissertation sec. 6.4): the particle
# filter over the target's pose with an occupancy depth map, the rollout
# world, push candidates and the information-gain push planner.
add_library(vantage_interactive beam_model.cpp target_renderer.cpp particle_filter.cpp rollout_world.cpp
            push_candidates.cpp interactive_session.cpp)
target_link_libraries(vantage_interactive PUBLIC vantage_sim vantage_recognition)

if(VANTAGE_BUILD_TESTS)
  add_subdirectory(test)
endif()
