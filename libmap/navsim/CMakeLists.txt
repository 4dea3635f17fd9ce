# Closed-loop repeat runs in the simulator (navd run --sim, navd bench-sim): the Navigator against
# the simulated camera and Pioneer, scored against the teach run's ground truth.
vmap_add_module(navsim
  SOURCES navsim.cc bench_sim.cc bench_draws.cc run_plot.cc
  HEADERS navsim.h run_plot.h
  PUBLIC_LIBS vmap_navigation vmap_sim nlohmann_json::nlohmann_json
  PRIVATE_LIBS vmap_ops vmap_mapping vmap_store vmap_io opencv_core opencv_imgproc)

if(VMAP_BUILD_TESTS)
  # Test support: teach maps recorded once per build and shared by the test processes.
  add_library(vmap_navsim_testing STATIC teach_cache.cc)
  target_link_libraries(vmap_navsim_testing PUBLIC vmap_navsim GTest::gtest PRIVATE vmap_core vmap_warnings)
  target_compile_definitions(vmap_navsim_testing PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

vmap_add_test(vmap_navsim_test LABELS closed-loop
  SOURCES navsim_test.cc
  LIBS vmap_navsim vmap_navsim_testing vmap_io)

# navd plot: the picture of a RUN.json, drawn from synthetic runs.
vmap_add_test(vmap_navsim_plot_test SOURCES run_plot_test.cc
  LIBS vmap_navsim nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)

if(VMAP_BUILD_BENCHMARKS)
  add_executable(vmap_navigation_benchmark navigation_benchmark.cc)
  target_link_libraries(vmap_navigation_benchmark PRIVATE vmap_navsim vmap_sim vmap_store benchmark::benchmark
                        vmap_warnings)
  target_compile_definitions(vmap_navigation_benchmark PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The held-out evaluation's random conditions (navd bench-sim --draws).
vmap_add_test(vmap_bench_draws_test SOURCES bench_draws_test.cc LIBS vmap_navsim vmap_sim)
