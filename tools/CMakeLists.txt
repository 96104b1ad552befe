add_executable(atlas
  main.cpp
  options.cpp
  simulate.cpp
  mesh.cpp
  meshing_options.cpp
  scan_files.cpp
  progress.cpp
  ingest.cpp
  check.cpp
  dem.cpp
  info.cpp
  token.cpp
  classify.cpp
)
target_link_libraries(atlas PRIVATE ta_sim ta_storage ta_meshing CLI11::CLI11 Threads::Threads ta_warnings ta_sanitize)
