# api: the HTTP/JSON surface without a transport: request in, response out.

# api/openapi.json, served by GET /openapi.json, compiled in as a string.
set(ta_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp)
add_custom_command(
  OUTPUT ${ta_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json -DOUTPUT=${ta_openapi_cpp}
          -DNAMESPACE=ta::api -DFUNCTION=openApiDocument -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding api/openapi.json"
  VERBATIM)

add_library(ta_api STATIC
  src/router.cpp
  src/conditional.cpp
  src/auth.cpp
  src/json.cpp
  src/query.cpp
  src/atlas_info.cpp
  src/submaps.cpp
  src/submap_json_cache.cpp
  src/scans.cpp
  src/multipart.cpp
  src/metrics.cpp
  src/elevation.cpp
  src/ogc.cpp
  src/openapi.cpp
  ${ta_openapi_cpp}
  src/admin.cpp
  src/classification.cpp
  src/traverse.cpp
  src/static_files.cpp
  src/dem.cpp
  src/site.cpp
  src/region.cpp
  src/tiles.cpp
)
target_include_directories(ta_api PUBLIC include)
target_link_libraries(ta_api
  PUBLIC ta_storage
  PRIVATE ta_warnings ta_sanitize nlohmann_json::nlohmann_json)
# Build time: every api file parses nlohmann-json; unity batches parse it
# once for several files.
set_target_properties(ta_api PROPERTIES UNITY_BUILD ${TA_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 6)
