# navd's operation layer: configuration, the safety supervisor, the operator socket, robot URLs
# and teach recording with a real robot and camera. Library code never prints: events go to a
# LogFn that navd routes to spdlog (vmap_daemon_spdlog, below, is not part of the installed package so
# that find_package(vmap) needs no spdlog).
# nav_run: `navd run` with a robot, the Navigator (libmap/navigation) between camera and robot.
vmap_add_module(daemon
  SOURCES safety.cc config.cc config_keys.cc operator_socket.cc teleop.cc robot_factory.cc map_camera.cc record_robot.cc
          drive_guard.cc run_log.cc nav_run.cc
  HEADERS log.h safety.h config.h operator_socket.h teleop.h robot_factory.h map_camera.h record_robot.h
          drive_guard.h run_log.h nav_run.h
  PUBLIC_LIBS vmap_core vmap_robot vmap_camera vmap_store vmap_ops vmap_mapping vmap_navigation
              nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE_LIBS vmap_io yaml-cpp opencv_core)

vmap_add_test(vmap_daemon_test SOURCES safety_test.cc config_test.cc operator_socket_test.cc teleop_test.cc
  drive_guard_test.cc run_log_test.cc
  LIBS vmap_daemon)
# Teach recording against the fake ARCOS robot on loopback TCP; the output goes through RunImport.
vmap_add_test(vmap_daemon_record_test SOURCES record_robot_test.cc
  LIBS vmap_daemon vmap_arcos_fake vmap_ops vmap_io vmap_store opencv_imgcodecs opencv_imgproc)

# The navigation loop of navd run against the fake ARCOS robot: a silent camera or robot, the
# operator's pause / resume / stop, the run record (the map: the shared simulator teach fixture).
vmap_add_test(vmap_daemon_nav_test LABELS closed-loop SOURCES nav_run_test.cc
  LIBS vmap_daemon vmap_arcos_fake vmap_teach_fixture opencv_imgcodecs nlohmann_json::nlohmann_json)

# spdlog for navd (stderr, journald priorities); test-free glue, not installed, not in vmap::map.
find_package(spdlog REQUIRED)
add_library(vmap_daemon_spdlog STATIC spdlog_sink.cc)
target_link_libraries(vmap_daemon_spdlog PUBLIC vmap_daemon PRIVATE spdlog::spdlog vmap_warnings)
