# Benchmarks: programs run by `make bench` (bench/run.sh), never by ctest.

# The simulator: site build, single scans (31k and 500k points, 1 thread and
# all), a 91-scan campaign. Figures in docs/BENCHMARKS.md.
add_executable(sim_bench sim_bench.cpp)
target_link_libraries(sim_bench PRIVATE ta_sim ta_warnings)
target_compile_definitions(sim_bench PRIVATE TA_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

# Meshing: per-stage speed and memory, the source work's Table 1, and the VTK
# pipeline side by side (bench/vtk_pipeline.py, Debian's python3-vtk9).
# CGAL's stock Delaunay triangulation, the host yardstick (stock_delaunay.hpp).
add_library(ta_bench_stock STATIC stock_delaunay.cpp)
target_link_libraries(ta_bench_stock PUBLIC ta_meshing PRIVATE ta_warnings CGAL::CGAL)

add_executable(mesh_bench mesh_bench.cpp)
target_link_libraries(mesh_bench PRIVATE ta_sim ta_meshing ta_formats ta_terrain ta_bench_stock ta_warnings)
# Where vtk_pipeline.py is, as an absolute path: __FILE__ may be relative
# (ccache's base_dir rewrites the paths it compiles), and the bench may run
# from any directory.
target_compile_definitions(mesh_bench PRIVATE TA_BENCH_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# The submap codec: Draco bytes per triangle and encode / decode time next to
# binary PLY and gzip'd PLY, Draco's speed settings and quantization budgets.
# The codec is storage's private header (our own code, linked privately).
add_executable(draco_bench draco_bench.cpp)
target_link_libraries(draco_bench PRIVATE ta_storage ta_sim ta_warnings ZLIB::ZLIB)
target_include_directories(draco_bench PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)

# Storage: region query latency over 1k/10k/100k submaps, insert throughput,
# bytes per submap on disk for a simulated campaign.
add_executable(storage_bench storage_bench.cpp)
target_link_libraries(storage_bench PRIVATE ta_storage ta_sim SQLite::SQLite3 Threads::Threads ta_warnings)

# Classification: the per-cell class map of a region computed on demand
# (cold and cached) against a stored map read from an indexed table, and the
# cost of one per-scan classification.
add_executable(classify_bench classify_bench.cpp)
target_link_libraries(classify_bench PRIVATE ta_storage ta_sim SQLite::SQLite3 ta_warnings)

# triangulateScan alone: time per run at a thread count, and a fingerprint
# of its result (the same for every thread count); with --stock, CGAL's
# Delaunay triangulation as it comes on the same sites (the host yardstick).
add_executable(triangulate_bench triangulate_bench.cpp)
target_link_libraries(triangulate_bench PRIVATE ta_sim ta_meshing ta_bench_stock ta_warnings)
target_include_directories(triangulate_bench PRIVATE ${PROJECT_SOURCE_DIR}/meshing/pipeline/src)

# Direction (b) of the decimation bound on the campaign (surface_proof.hpp):
# scans over the bound, proven and attained figures, the proof's cost.
add_executable(surface_bench surface_bench.cpp)
target_link_libraries(surface_bench PRIVATE ta_sim ta_meshing ta_warnings)

# Levels of detail: the extra ingest time they cost, as a same-command ratio
# (levels on against off, in pairs), and what they hold.
add_executable(levels_bench levels_bench.cpp)
target_link_libraries(levels_bench PRIVATE ta_storage ta_sim ta_warnings)

# Traversability: the physics-based per-cell classes against the simulator's
# per-cell truth on an untuned site (the scorer is tests/support's, shared
# with meshing_tests' lower bound).
add_executable(traverse_bench traverse_bench.cpp)
target_link_libraries(traverse_bench PRIVATE ta_sim ta_meshing ta_terrain ta_traverse ta_warnings)
target_include_directories(traverse_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# Traversability over the atlas: the whole site's cost map at 0.1 m, cold
# and warm, and route latency (p50, p99) on the 91-scan demo atlas.
add_executable(route_bench route_bench.cpp)
target_link_libraries(route_bench PRIVATE ta_storage ta_sim ta_warnings)

# The atlas on PostgreSQL (issue 24), each against SQLite or a plain file
# copy in the same run, on a throwaway cluster the program starts itself (the
# tests' helper, tests/support/pg_cluster.cpp, its template kept in the build
# tree as the tests keep theirs): ingest throughput of 1, 2 and 4 `atlas
# worker` processes, region-query latency at 10k and 100k submaps, and `atlas
# copy` both ways against `atlas check` of the same atlas.
foreach(bench worker_bench backends_bench copy_bench)
  add_executable(${bench} ${bench}.cpp ${PROJECT_SOURCE_DIR}/tests/support/pg_cluster.cpp)
  target_link_libraries(${bench} PRIVATE ta_storage ta_sim PkgConfig::LIBPQ Threads::Threads
                                         ta_warnings)
  target_include_directories(${bench} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${bench} PRIVATE TA_PG_TEMPLATE_ROOT="${CMAKE_BINARY_DIR}/pg_templates")
endforeach()
target_compile_definitions(worker_bench PRIVATE TA_ATLAS_PATH="$<TARGET_FILE:atlas>")
add_dependencies(worker_bench atlas)
