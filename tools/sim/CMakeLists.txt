# The Mars-terrain scan simulator: a procedural site, a ray-casting LIDAR,
# campaigns and the coarse DEM. Used by `atlas simulate`, tests and benches.
add_library(ta_sim STATIC
  src/noise.cpp
  src/site.cpp
  src/raycast.cpp
  src/lidar.cpp
  src/campaign.cpp
  src/dem.cpp
  src/cell_truth.cpp
)
target_include_directories(ta_sim PUBLIC include)
target_link_libraries(ta_sim
  PUBLIC ta_core ta_formats
  PRIVATE ta_warnings ta_sanitize Threads::Threads nlohmann_json::nlohmann_json)
