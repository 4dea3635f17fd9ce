# Navigation along a taught route: the route loaded for navigation (nav_route), the options
# (nav_options: settings apart from tuning), and the Navigator's components: the prepared frame
# (nav_frame), the taught path's geometry (taught_path), initial localization (localizer), one
# view measurer per family (view_measure: lines_measurer with corner_tracker, mi_measurer, and
# their shared view_geometry), the place along the edge (edge_place), key-image switching
# (key_switcher), route progress (route_progress: lost, end), the servo controller
# (servo_controller, with the laws of control); the Navigator orchestrates them per frame.
# Open-loop replay (replay) runs it over recorded frames.
vmap_add_module(navigation
  SOURCES nav_route.cc control.cc nav_options.cc nav_frame.cc taught_path.cc view_geometry.cc localizer.cc
          corner_tracker.cc lines_measurer.cc mi_measurer.cc view_measure.cc edge_place.cc key_switcher.cc
          route_progress.cc servo_controller.cc navigator.cc replay.cc
  HEADERS nav_route.h control.h nav_options.h nav_frame.h taught_path.h view_geometry.h localizer.h corner_tracker.h
          lines_measurer.h mi_measurer.h view_measure.h edge_place.h key_switcher.h route_progress.h
          servo_controller.h navigator.h replay.h
  PUBLIC_LIBS vmap_mapping vmap_store vmap_features vmap_similarity vmap_geometry
  PRIVATE_LIBS vmap_io opencv_imgproc opencv_imgcodecs opencv_calib3d)

# The teach-run fixture the navigation tests share (navigation, navsim, navd).
if(VMAP_BUILD_TESTS)
  add_library(vmap_teach_fixture STATIC teach_fixture_test_util.cc)
  target_link_libraries(vmap_teach_fixture PUBLIC vmap_mapping vmap_io GTest::gtest PRIVATE vmap_navsim vmap_warnings)
  target_compile_definitions(vmap_teach_fixture PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

vmap_add_test(vmap_navigation_test LABELS closed-loop
  SOURCES control_test.cc navigator_test.cc
  LIBS vmap_navigation vmap_teach_fixture vmap_sim)

# Open-loop replay (navd replay) on a teach run of the simulator (the fixture is libmap/navsim's)
# and on the real office sequence of ../shared/data (skipped where it is absent).
vmap_add_test(vmap_replay_test LABELS closed-loop
  SOURCES replay_test.cc
  LIBS vmap_navigation vmap_ops vmap_navsim_testing opencv_imgcodecs opencv_imgproc)

# The Navigator's components without the renderer or the simulator: routes built by hand
# (nav_units_test_util.h) and synthetic images.
vmap_add_test(vmap_navigation_units_test
  SOURCES taught_path_test.cc view_geometry_test.cc edge_place_test.cc key_switcher_test.cc route_progress_test.cc
          servo_controller_test.cc localizer_test.cc
  LIBS vmap_navigation)
