# meshing/: five rooms, each its own library, so the link graph keeps the
# promises the folder names make:
#
#   core/      ta_core     the shared vocabulary (Result, ids, time, Pose,
#                          Scan, Mesh, DemGrid); std and Eigen only; namespace ta
#   meshing/   ta_meshing  the pipeline: crop, angular Delaunay, shadow
#   (pipeline/)            filter, decimation, measurement, statistics; CGAL
#                          privately; no I/O (it links no format); ta::meshing
#   formats/   ta_formats  file readers and writers: PLY, XYZ, PCD, LAS, the CSA
#                          dataset's pose, sidecars, ESRI grids, the report
#                          JSON; nlohmann-json privately; ta::formats
#   terrain/   ta_terrain  classification, class maps, merged meshes, the
#                          decimation table; ta::terrain
#   traverse/  ta_traverse where a rover can drive: height grids, rover
#                          profiles, per-cell costs and their merge, routes;
#                          std and Eigen only, no I/O; ta::traverse
#
# Arrows point one way: traverse -> terrain -> formats -> meshing -> core.

add_library(ta_core STATIC
  core/src/result.cpp
  core/src/exit_code.cpp
  core/src/ids.cpp
  core/src/time.cpp
  core/src/pose.cpp
  core/src/bounds.cpp
  core/src/number_text.cpp
  core/src/scan.cpp
  core/src/mesh.cpp
  core/src/dem_grid.cpp
)
# ta/core/version.hpp: the project's version, generated at configure time.
configure_file(core/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/ta/core/version.hpp @ONLY)
target_include_directories(ta_core PUBLIC core/include ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(ta_core PUBLIC Eigen3::Eigen PRIVATE ta_warnings ta_sanitize)

add_library(ta_meshing STATIC
  pipeline/src/triangulate.cpp
  pipeline/src/triangulate_crop.cpp
  pipeline/src/triangulate_seam.cpp
  pipeline/src/triangulate_duplicates.cpp
  pipeline/src/triangulate_delaunay.cpp
  pipeline/src/triangulate_order.cpp
  pipeline/src/triangulate_parts.cpp
  pipeline/src/triangulate_certify.cpp
  pipeline/src/triangulate_canonical.cpp
  pipeline/src/triangulate_flat.cpp
  pipeline/src/shadow.cpp
  pipeline/src/decimate.cpp
  pipeline/src/decimate_fans.cpp
  pipeline/src/decimate_quadric.cpp
  pipeline/src/decimate_strips.cpp
  pipeline/src/decimator.cpp
  pipeline/src/measure.cpp
  pipeline/src/statistics.cpp
  pipeline/src/pipeline.cpp
  pipeline/src/surface_distance.cpp
  pipeline/src/surface_proof.cpp
  pipeline/src/surface_proof_overlay.cpp
  pipeline/src/surface_proof_pieces.cpp
  pipeline/src/surface_proof_sides.cpp
  pipeline/src/surface_proof_triangle.cpp
)
target_include_directories(ta_meshing PUBLIC pipeline/include)
target_link_libraries(ta_meshing PUBLIC ta_core PRIVATE ta_warnings ta_sanitize CGAL::CGAL)

add_library(ta_formats STATIC
  formats/src/json_limits.cpp
  formats/src/sidecar.cpp
  formats/src/ply.cpp
  formats/src/xyz.cpp
  formats/src/pcd.cpp
  formats/src/lzf.cpp
  formats/src/las.cpp
  formats/src/files.cpp
  formats/src/report_json.cpp
  formats/src/esri_grid.cpp
)
target_include_directories(ta_formats PUBLIC formats/include)
# ta_meshing is public: the report JSON writes the pipeline's own report type.
target_link_libraries(ta_formats PUBLIC ta_core ta_meshing PRIVATE ta_warnings ta_sanitize nlohmann_json::nlohmann_json)

# The default class model, made by `atlas train` (docs/BENCHMARKS.md,
# "Classification"), compiled in so a fresh atlas can install it.
set(ta_default_model_cpp ${CMAKE_CURRENT_BINARY_DIR}/default_model_embedded.cpp)
add_custom_command(
  OUTPUT ${ta_default_model_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/terrain/models/default_model.json
          -DOUTPUT=${ta_default_model_cpp} -DNAMESPACE=ta::terrain -DFUNCTION=defaultTerrainModelText
          -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/terrain/models/default_model.json ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding the default class model")

add_library(ta_terrain STATIC
  terrain/src/classify.cpp
  terrain/src/class_map.cpp
  terrain/src/cell_rule.cpp
  terrain/src/merge.cpp
  terrain/src/decimation_table.cpp
  ${ta_default_model_cpp}
)
target_include_directories(ta_terrain PUBLIC terrain/include)
target_link_libraries(ta_terrain
  PUBLIC ta_core ta_meshing
  PRIVATE ta_formats ta_warnings ta_sanitize nlohmann_json::nlohmann_json)

add_library(ta_traverse STATIC
  traverse/src/height_grid.cpp
  traverse/src/profile.cpp
  traverse/src/cost.cpp
  traverse/src/route.cpp
  traverse/src/classes.cpp
)
target_include_directories(ta_traverse PUBLIC traverse/include)
# ta_terrain for the per-cell rule (cell_rule.hpp), which its merge follows.
target_link_libraries(ta_traverse PUBLIC ta_core PRIVATE ta_terrain ta_warnings ta_sanitize)
