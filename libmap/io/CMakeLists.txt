vmap_add_module(io
  SOURCES calibration.cc
  HEADERS calibration.h
  PUBLIC_LIBS vmap_core
  PRIVATE_LIBS yaml-cpp opencv_core)

vmap_add_test(vmap_io_test SOURCES calibration_test.cc LIBS vmap_io)
