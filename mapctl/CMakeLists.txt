add_executable(mapctl main.cc progress.cc)
target_link_libraries(mapctl PRIVATE vmap::map CLI11::CLI11 vmap_warnings)
target_compile_definitions(mapctl PRIVATE VMAP_VERSION="${PROJECT_VERSION}")
install(TARGETS mapctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
