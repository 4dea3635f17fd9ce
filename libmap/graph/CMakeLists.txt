# The topological graph of the visual memory: junctions between teach runs (link), route
# planning with Boost.Graph, and the graph drawn with Graphviz.
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(GVC REQUIRED IMPORTED_TARGET libgvc)

vmap_add_module(graph
  SOURCES graph.cc link.cc graph_ops.cc graph_export.cc
  HEADERS graph.h link.h graph_ops.h graph_export.h
  PUBLIC_LIBS vmap_store vmap_core
  PRIVATE_LIBS vmap_mapping vmap_features vmap_similarity vmap_geometry Boost::headers PkgConfig::GVC
               opencv_imgproc Threads::Threads)

vmap_add_test(vmap_graph_test
  SOURCES graph_test.cc
  LIBS vmap_graph vmap_store)

if(VMAP_BUILD_BENCHMARKS)
  add_executable(vmap_graph_benchmark graph_benchmark.cc)
  target_link_libraries(vmap_graph_benchmark PRIVATE vmap_graph vmap_store vmap_sim vmap_ops vmap_mapping
                        benchmark::benchmark vmap_warnings)
  target_compile_definitions(vmap_graph_benchmark PRIVATE VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Junctions found on simulated teach runs of data/worlds/floor.yaml, scored against the
# simulator's ground truth, and the link commands' map-editing rules.
vmap_add_test(vmap_link_test LABELS closed-loop
  SOURCES link_test.cc
  LIBS vmap_graph vmap_sim vmap_ops vmap_mapping vmap_store)
