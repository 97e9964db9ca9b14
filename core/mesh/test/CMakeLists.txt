vantage_test(mesh_test SOURCES mesh_test.cpp mesh_io_test.cpp builtin_objects_test.cpp LIBS vantage_mesh)
