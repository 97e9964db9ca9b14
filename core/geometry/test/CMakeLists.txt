vantage_test(geometry_test SOURCES pose_test.cpp camera_test.cpp view_sphere_test.cpp LIBS vantage_geometry)
