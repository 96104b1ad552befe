# api: the HTTP/JSON surface without a transport: request in, response out.
add_library(ta_api STATIC
  src/router.cpp
  src/json.cpp
  src/query.cpp
  src/atlas_info.cpp
  src/submaps.cpp
  src/scans.cpp
  src/elevation.cpp
  src/admin.cpp
  src/classification.cpp
)
target_include_directories(ta_api PUBLIC include)
target_link_libraries(ta_api
  PUBLIC ta_storage
  PRIVATE ta_warnings ta_sanitize nlohmann_json::nlohmann_json)
