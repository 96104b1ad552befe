add_executable(atlas
  main.cpp
  options.cpp
  simulate.cpp
  mesh.cpp
)
target_link_libraries(atlas PRIVATE ta_sim ta_meshing CLI11::CLI11 ta_warnings ta_sanitize)
