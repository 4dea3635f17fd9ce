# Test support (synthetic sequences) and integration tests of the command-line tools.
add_library(vmap_test_support STATIC support/synthetic.cc)
target_include_directories(vmap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vmap_test_support PUBLIC vmap_io opencv_core opencv_imgproc opencv_imgcodecs)

vmap_add_test(vmap_ops_test
  SOURCES ${PROJECT_SOURCE_DIR}/libmap/ops/import_test.cc
  LIBS vmap_ops vmap_io vmap_test_support opencv_videoio SQLite::SQLite3)

