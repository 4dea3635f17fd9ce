vmap_add_module(geometry
  SOURCES line2.cc trifocal.cc essential.cc
  HEADERS line2.h trifocal.h essential.h
  PUBLIC_LIBS vmap_core Eigen3::Eigen opencv_core
  PRIVATE_LIBS opencv_calib3d)

vmap_add_test(vmap_geometry_test
  SOURCES line2_test.cc trifocal_test.cc essential_test.cc
  LIBS vmap_geometry opencv_calib3d)
