ptzmr_add_layer_tests(LIBS ptzmr_render ${OpenCV_LIBS})
