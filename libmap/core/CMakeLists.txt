vmap_add_module(core
  SOURCES status.cc sha256.cc files.cc image_io.cc matrix_blob.cc clock.cc
  HEADERS status.h sha256.h files.h image_io.h matrix_blob.h types.h clock.h
  PUBLIC_LIBS opencv_core Threads::Threads
  PRIVATE_LIBS opencv_imgcodecs)

vmap_add_test(vmap_core_test
  SOURCES status_test.cc sha256_test.cc files_test.cc image_io_test.cc matrix_blob_test.cc
          clock_test.cc
  LIBS vmap_core opencv_imgcodecs)
