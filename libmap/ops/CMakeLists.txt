vmap_add_module(ops
  SOURCES import.cc inspect.cc
  HEADERS import.h inspect.h
  PUBLIC_LIBS vmap_store nlohmann_json::nlohmann_json
  PRIVATE_LIBS vmap_io opencv_videoio opencv_imgcodecs)

# Tests: libmap/ops/import_test.cc is built in tests/CMakeLists.txt (it uses the synthetic-sequence support library).
