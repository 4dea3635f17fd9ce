# navd's operation layer: configuration, the safety supervisor, the operator socket, robot URLs
# and teach recording with a real robot and camera. Library code never prints: events go to a
# LogFn that navd routes to spdlog (navd_log, below, is not part of the installed package so
# that find_package(vmap) needs no spdlog).
vmap_add_module(daemon
  SOURCES safety.cc config.cc operator_socket.cc
  HEADERS log.h safety.h config.h operator_socket.h
  PUBLIC_LIBS vmap_core vmap_robot vmap_camera nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE_LIBS yaml-cpp)

vmap_add_test(vmap_daemon_test SOURCES safety_test.cc config_test.cc operator_socket_test.cc LIBS vmap_daemon)
