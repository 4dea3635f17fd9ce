vmap_add_module(features
  SOURCES lines.cc points.cc
  HEADERS lines.h points.h
  PUBLIC_LIBS vmap_geometry opencv_core
  PRIVATE_LIBS opencv_imgproc opencv_features2d opencv_video opencv_ximgproc)

vmap_add_test(vmap_features_test
  SOURCES lines_test.cc points_test.cc
  LIBS vmap_features opencv_imgcodecs opencv_imgproc opencv_calib3d opencv_line_descriptor)
