add_executable(navd main.cc)
target_link_libraries(navd PRIVATE vmap_sim vmap_io CLI11::CLI11 nlohmann_json::nlohmann_json vmap_warnings)
# Robot-side commands (issue 7): record --robot, status/pause/resume/stop.
target_sources(navd PRIVATE daemon_cli.cc)
target_link_libraries(navd PRIVATE vmap_daemon vmap_daemon_spdlog)
# Navigation commands (issue 6): run (--sim and --robot), replay, bench-sim; plot of a RUN.json.
target_sources(navd PRIVATE plot_cli.cc)
target_link_libraries(navd PRIVATE vmap_navigation vmap_navsim)
target_compile_definitions(navd PRIVATE VMAP_WORLDS_DIR="${PROJECT_SOURCE_DIR}/data/worlds")
target_compile_definitions(navd PRIVATE VMAP_VERSION="${PROJECT_VERSION}")
install(TARGETS navd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# navd's robot commands end to end: record --robot against the fake ARCOS robot on loopback TCP,
# status/stop against an operator socket served by the test.
# navd run --robot repeats a simulator teach run's route (vmap_teach_fixture) with the fake robot;
# mapctl inspect lists the run.
vmap_add_test(navd_robot_test LABELS closed-loop SOURCES navd_robot_test.cc
  LIBS vmap_daemon vmap_arcos_fake vmap_ops vmap_io vmap_teach_fixture opencv_imgcodecs opencv_imgproc
       nlohmann_json::nlohmann_json)
if(TARGET navd_robot_test)
  add_dependencies(navd_robot_test navd mapctl)
  target_compile_definitions(navd_robot_test PRIVATE NAVD_PATH="$<TARGET_FILE:navd>"
                             MAPCTL_PATH="$<TARGET_FILE:mapctl>")
endif()

# navd/navd.example.yaml and the key reference in docs/configuration.md (between its CONFIG KEYS
# markers) are generated from the key table (libmap/daemon/config_keys.cc); config_test checks
# them. After a change to the table: cmake --build BUILD --target navd-config-docs
add_custom_target(navd-config-docs
  COMMAND ${CMAKE_COMMAND} -DNAVD=$<TARGET_FILE:navd> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -P ${PROJECT_SOURCE_DIR}/cmake/NavdConfigDocs.cmake
  DEPENDS navd
  COMMENT "navd config --example and --reference into navd/navd.example.yaml and docs/configuration.md"
  VERBATIM)
