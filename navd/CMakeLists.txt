add_executable(navd main.cc)
target_link_libraries(navd PRIVATE vmap_sim vmap_io CLI11::CLI11 nlohmann_json::nlohmann_json vmap_warnings)
target_compile_definitions(navd PRIVATE VMAP_VERSION="${PROJECT_VERSION}")
install(TARGETS navd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
