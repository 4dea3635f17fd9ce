# The simulator: world files, a CPU renderer, the simulated Pioneer and teach recording.
vmap_add_module(sim
  SOURCES texture.cc world.cc camera.cc renderer.cc sim_robot.cc record.cc
  HEADERS texture.h world.h camera.h renderer.h sim_robot.h record.h
  PUBLIC_LIBS vmap_core vmap_robot Eigen3::Eigen opencv_core
  PRIVATE_LIBS vmap_io yaml-cpp opencv_imgproc opencv_imgcodecs opencv_calib3d)

vmap_add_test(vmap_sim_test
  SOURCES world_test.cc camera_test.cc renderer_test.cc sim_robot_test.cc record_test.cc
  LIBS vmap_sim vmap_ops vmap_io opencv_imgcodecs opencv_imgproc opencv_features2d opencv_calib3d)

if(VMAP_BUILD_BENCHMARKS)
  add_executable(vmap_sim_bench render_bench.cc)
  target_link_libraries(vmap_sim_bench PRIVATE vmap_sim benchmark::benchmark vmap_warnings)
  target_compile_definitions(vmap_sim_bench PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# A developer tool: one rendered view of a world to a PNG (README frames).
add_executable(vmap_sim_snapshot snapshot_main.cc)
target_link_libraries(vmap_sim_snapshot PRIVATE vmap_sim vmap_warnings)
