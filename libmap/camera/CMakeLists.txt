# Frame sources for navd: live cameras (V4L2 or any OpenCV VideoCapture source), video files,
# folders replayed at a rate, and the hook for the simulated camera.
vmap_add_module(camera
  SOURCES frame_source.cc
  HEADERS frame_source.h bounded_queue.h
  PUBLIC_LIBS vmap_core opencv_core Threads::Threads
  PRIVATE_LIBS opencv_imgcodecs opencv_videoio)

vmap_add_test(vmap_camera_test SOURCES frame_source_test.cc bounded_queue_test.cc
  LIBS vmap_camera vmap_io opencv_imgcodecs opencv_videoio)
