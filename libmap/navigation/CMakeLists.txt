# Navigation along a taught route: the route loaded for navigation, localization, key switching,
# the IBVS control laws, the lost/relocalize logic (the Navigator), and open-loop replay.
vmap_add_module(navigation
  SOURCES nav_route.cc control.cc navigator.cc replay.cc
  HEADERS nav_route.h control.h navigator.h replay.h
  PUBLIC_LIBS vmap_mapping vmap_store vmap_features vmap_similarity vmap_geometry
  PRIVATE_LIBS vmap_io opencv_imgproc opencv_imgcodecs opencv_calib3d)

# The teach-run fixture the navigation tests share (navigation, navsim, navd).
if(VMAP_BUILD_TESTS)
  add_library(vmap_teach_fixture STATIC teach_fixture_test_util.cc)
  target_link_libraries(vmap_teach_fixture PUBLIC vmap_mapping vmap_io GTest::gtest PRIVATE vmap_navsim vmap_warnings)
  target_compile_definitions(vmap_teach_fixture PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

vmap_add_test(vmap_navigation_test
  SOURCES control_test.cc navigator_test.cc
  LIBS vmap_navigation vmap_teach_fixture vmap_sim)

# Open-loop replay (navd replay) on a teach run of the simulator (the fixture is libmap/navsim's)
# and on the real office sequence of ../shared/data (skipped where it is absent).
vmap_add_test(vmap_replay_test
  SOURCES replay_test.cc
  LIBS vmap_navigation vmap_ops vmap_navsim_testing opencv_imgcodecs opencv_imgproc)
