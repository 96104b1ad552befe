# meshing: the pure geometry core and the shared vocabulary. Eigen and CGAL
# only; CGAL never shows in a public header. nlohmann-json reads the sidecar
# format and the class models privately.
# The default class model, made by `atlas train` (docs/BENCHMARKS.md,
# "Classification"), compiled in so a fresh atlas can install it.
set(ta_default_model_cpp ${CMAKE_CURRENT_BINARY_DIR}/default_model_embedded.cpp)
add_custom_command(
  OUTPUT ${ta_default_model_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/models/default_model.json
          -DOUTPUT=${ta_default_model_cpp} -P ${CMAKE_CURRENT_SOURCE_DIR}/models/embed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/models/default_model.json ${CMAKE_CURRENT_SOURCE_DIR}/models/embed.cmake
  COMMENT "Embedding the default class model")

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
  src/triangulate_crop.cpp
  src/triangulate_seam.cpp
  src/triangulate_duplicates.cpp
  src/triangulate_delaunay.cpp
  src/triangulate_order.cpp
  src/triangulate_parts.cpp
  src/triangulate_certify.cpp
  src/triangulate_canonical.cpp
  src/triangulate_flat.cpp
  src/shadow.cpp
  src/decimate.cpp
  src/measure.cpp
  src/statistics.cpp
  src/pipeline.cpp
  src/report_json.cpp
  src/merge.cpp
  src/surface_distance.cpp
  src/decimation_table.cpp
  src/classify.cpp
  src/class_map.cpp
  ${ta_default_model_cpp}
)
target_include_directories(ta_meshing PUBLIC include)
target_link_libraries(ta_meshing
  PUBLIC Eigen3::Eigen
  PRIVATE ta_warnings ta_sanitize nlohmann_json::nlohmann_json CGAL::CGAL)
