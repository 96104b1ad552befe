# meshing: the pure geometry core and the shared vocabulary. Eigen and CGAL
# only; CGAL never shows in a public header. nlohmann-json reads the sidecar
# format privately.
add_library(ta_meshing STATIC
  src/result.cpp
  src/ids.cpp
  src/pose.cpp
  src/scan.cpp
  src/time.cpp
  src/sidecar.cpp
  src/ply.cpp
  src/xyz.cpp
  src/files.cpp
  src/mesh.cpp
  src/triangulate.cpp
  src/shadow.cpp
  src/decimate.cpp
  src/measure.cpp
  src/statistics.cpp
  src/pipeline.cpp
  src/report_json.cpp
  src/merge.cpp
  src/surface_distance.cpp
  src/decimation_table.cpp
)
target_include_directories(ta_meshing PUBLIC include)
target_link_libraries(ta_meshing
  PUBLIC Eigen3::Eigen
  PRIVATE ta_warnings ta_sanitize nlohmann_json::nlohmann_json CGAL::CGAL)
