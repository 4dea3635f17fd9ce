# Key-image selection (mapctl select-keys) and key-image export.
vmap_add_module(mapping
  SOURCES trackers.cc select_keys.cc contact_sheet.cc key_features.cc
  HEADERS trackers.h select_keys.h contact_sheet.h key_features.h
  PUBLIC_LIBS vmap_store vmap_features vmap_similarity vmap_geometry Threads::Threads
  PRIVATE_LIBS opencv_imgproc)

# slow: records simulator teach runs (about 2 minutes).
vmap_add_test(vmap_mapping_test LABELS slow
  SOURCES select_keys_test.cc
  LIBS vmap_mapping vmap_ops vmap_sim)

if(VMAP_BUILD_BENCHMARKS)
  add_executable(vmap_select_keys_benchmark select_keys_benchmark.cc)
  target_link_libraries(vmap_select_keys_benchmark PRIVATE vmap_mapping vmap_ops vmap_sim benchmark::benchmark vmap_warnings)
  target_compile_definitions(vmap_select_keys_benchmark PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
endif()
