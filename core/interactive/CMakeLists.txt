# interactive/: interactive recognition (dissertation sec. 6.4): the particle
# filter over the target's pose with an occupancy depth map, the rollout
# world, push candidates and the information-gain push planner.
set(_interactive_sources rollout_world.cpp push_candidates.cpp interactive_session.cpp)
foreach(f beam_model.cpp target_renderer.cpp particle_filter.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    list(APPEND _interactive_sources ${f})
  endif()
endforeach()
add_library(vantage_interactive ${_interactive_sources})
target_link_libraries(vantage_interactive PUBLIC vantage_sim vantage_recognition)

if(VANTAGE_BUILD_TESTS)
  vantage_test(rollout_test SOURCES test/rollout_test.cpp LIBS vantage_interactive)
  vantage_test(interactive_session_test SOURCES test/interactive_session_test.cpp LIBS vantage_interactive)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test/CMakeLists.txt AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test/particle_filter_test.cpp)
    add_subdirectory(test)
  endif()
endif()
