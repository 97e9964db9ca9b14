vantage_test(sim_test SOURCES scene_test.cpp scene_generator_test.cpp LIBS vantage_sim)
