# Test support (synthetic sequences) and integration tests of the command-line tools.
add_library(vmap_test_support STATIC support/synthetic.cc)
target_include_directories(vmap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vmap_test_support PUBLIC vmap_io opencv_core opencv_imgproc opencv_imgcodecs)

vmap_add_test(vmap_ops_test
  SOURCES ${PROJECT_SOURCE_DIR}/libmap/ops/import_test.cc
  LIBS vmap_ops vmap_io vmap_test_support opencv_videoio SQLite::SQLite3)


# closed-loop: navd run --sim, bench-sim and the graph commands on simulator teach runs.
vmap_add_test(vmap_cli_test LABELS closed-loop
  SOURCES cli_test.cc
  LIBS vmap_core vmap_store vmap_test_support nlohmann_json::nlohmann_json)
add_dependencies(vmap_cli_test mapctl navd)
target_compile_definitions(vmap_cli_test PRIVATE
  MAPCTL_PATH="$<TARGET_FILE:mapctl>" NAVD_PATH="$<TARGET_FILE:navd>")

# The installed CMake package works for a program outside the tree.
add_test(NAME package_consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/run.sh ${PROJECT_BINARY_DIR})
# slow: installs the whole build, which the quick target does not build.
set_tests_properties(package_consumer PROPERTIES TIMEOUT 300 LABELS slow)
