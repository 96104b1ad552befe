add_executable(atlas
  main.cpp
  simulate.cpp
  mesh.cpp
  scan_files.cpp
  progress.cpp
  ingest.cpp
  check.cpp
  dem.cpp
  info.cpp
  token.cpp
  export.cpp
  raster_io.cpp
  compact.cpp
  report.cpp
  svg_plot.cpp
  classify.cpp
)
target_link_libraries(atlas PRIVATE ta_cli ta_sim ta_storage CLI11::CLI11 Threads::Threads ta_warnings ta_sanitize)
# GeoTIFF and other rasters (tools/raster_io.cpp, the only user of GDAL).
target_link_libraries(atlas PRIVATE GDAL::GDAL)
# Build time: every command file parses CLI11 (header-only) and JSON; unity
# batches parse them once for several files.
set_target_properties(atlas PROPERTIES UNITY_BUILD ${TA_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 6)
