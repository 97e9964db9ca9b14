vantage_test(render_test SOURCES renderer_test.cpp noise_test.cpp image_io_test.cpp builtin_render_test.cpp LIBS vantage_render)
vantage_test(draw_test SOURCES draw_test.cpp LIBS vantage_render)
