vmap_add_module(matching
  SOURCES match.cc
  HEADERS match.h
  PUBLIC_LIBS vmap_core vmap_features vmap_similarity vmap_geometry nlohmann_json::nlohmann_json
  PRIVATE_LIBS vmap_io opencv_imgproc)

vmap_add_test(vmap_matching_test
  SOURCES match_test.cc mapctl_match_test.cc
  LIBS vmap_matching nlohmann_json::nlohmann_json)
if(TARGET vmap_matching_test)
  target_compile_definitions(vmap_matching_test PRIVATE MAPCTL_PATH="$<TARGET_FILE:mapctl>")
  add_dependencies(vmap_matching_test mapctl)
endif()

# Speed of each measurement stage on 640x480 frames (Google Benchmark; not a test).
if(VMAP_BUILD_BENCHMARKS)
  add_executable(vmap_measurement_benchmark measurement_benchmark.cc)
  target_link_libraries(vmap_measurement_benchmark PRIVATE vmap_matching vmap_features vmap_similarity
                        vmap_geometry vmap_sim opencv_imgcodecs benchmark::benchmark vmap_warnings)
  target_compile_definitions(vmap_measurement_benchmark PRIVATE
    VMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data" VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
