add_executable(navd main.cc)
target_link_libraries(navd PRIVATE vmap_sim vmap_io CLI11::CLI11 nlohmann_json::nlohmann_json vmap_warnings)
# Robot-side commands (issue 7): record --robot, status/pause/resume/stop.
target_sources(navd PRIVATE daemon_cli.cc)
target_link_libraries(navd PRIVATE vmap_daemon vmap_daemon_spdlog)
target_compile_definitions(navd PRIVATE VMAP_VERSION="${PROJECT_VERSION}")
install(TARGETS navd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# navd's robot commands end to end: record --robot against the fake ARCOS robot on loopback TCP,
# status/stop against an operator socket served by the test.
vmap_add_test(navd_robot_test SOURCES navd_robot_test.cc
  LIBS vmap_daemon vmap_arcos_fake vmap_ops vmap_io opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json)
if(TARGET navd_robot_test)
  add_dependencies(navd_robot_test navd)
  target_compile_definitions(navd_robot_test PRIVATE NAVD_PATH="$<TARGET_FILE:navd>")
endif()
