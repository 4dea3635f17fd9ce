vmap_add_module(ops
  SOURCES import.cc inspect.cc
  HEADERS import.h inspect.h
  PUBLIC_LIBS vmap_store nlohmann_json::nlohmann_json
  PRIVATE_LIBS vmap_io opencv_videoio opencv_imgcodecs)

vmap_add_test(vmap_ops_test SOURCES import_test.cc LIBS vmap_ops vmap_io opencv_imgcodecs opencv_videoio opencv_imgproc)
