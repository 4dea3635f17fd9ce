add_executable(navd main.cc)
target_link_libraries(navd PRIVATE vmap_sim vmap_io CLI11::CLI11 nlohmann_json::nlohmann_json vmap_warnings)
# Robot-side commands (issue 7): record --robot, status/pause/resume/stop.
target_sources(navd PRIVATE daemon_cli.cc)
target_link_libraries(navd PRIVATE vmap_daemon vmap_daemon_spdlog)
target_compile_definitions(navd PRIVATE VMAP_VERSION="${PROJECT_VERSION}")
install(TARGETS navd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
