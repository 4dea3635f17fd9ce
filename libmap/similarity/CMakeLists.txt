vmap_add_module(similarity
  SOURCES mutual_information.cc thumbnail.cc
  HEADERS mutual_information.h thumbnail.h
  PUBLIC_LIBS vmap_core Eigen3::Eigen opencv_core
  PRIVATE_LIBS opencv_imgproc)

vmap_add_test(vmap_similarity_test
  SOURCES mutual_information_test.cc
  LIBS vmap_similarity opencv_imgcodecs opencv_imgproc)
