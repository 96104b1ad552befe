include(Catch)

# Catch2's main is compiled once and shared by every test binary.
add_library(ta_catch_main OBJECT support/catch_main.cpp)
target_link_libraries(ta_catch_main PUBLIC Catch2::Catch2)

function(ta_add_test_binary name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} $<TARGET_OBJECTS:ta_catch_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ta_warnings ta_sanitize ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  catch_discover_tests(${name} TEST_PREFIX "${name}: " PROPERTIES TIMEOUT 600)
endfunction()

ta_add_test_binary(meshing_tests
  SOURCES
    meshing/result_test.cpp
    meshing/time_test.cpp
    meshing/sidecar_test.cpp
    meshing/ply_test.cpp
    meshing/xyz_test.cpp
    meshing/mesh_test.cpp
    meshing/triangulate_test.cpp
    meshing/shadow_test.cpp
    meshing/decimate_test.cpp
    meshing/statistics_test.cpp
    meshing/pipeline_test.cpp
    meshing/robustness_test.cpp
  LIBS ta_meshing ta_sim nlohmann_json::nlohmann_json)

ta_add_test_binary(sim_tests
  SOURCES
    sim/site_test.cpp
    sim/lidar_test.cpp
    sim/campaign_test.cpp
  LIBS ta_sim)

ta_add_test_binary(api_tests
  SOURCES api/router_test.cpp api/submaps_test.cpp api/elevation_test.cpp api/atlas_info_test.cpp
    api/admin_test.cpp api/classification_test.cpp api/glb_test.cpp
  LIBS ta_api ta_storage ta_sim SQLite::SQLite3 nlohmann_json::nlohmann_json)

ta_add_test_binary(server_tests
  SOURCES server/health_test.cpp
  LIBS ta_meshing Boost::system Threads::Threads)
target_compile_definitions(server_tests PRIVATE TA_ATLASD_PATH="$<TARGET_FILE:atlasd>")
add_dependencies(server_tests atlasd)

# Storage tests may reach the module's private headers (codec, migrations).
file(GLOB ta_storage_test_sources CONFIGURE_DEPENDS storage/*_test.cpp)
ta_add_test_binary(storage_tests
  SOURCES ${ta_storage_test_sources}
  LIBS ta_storage ta_sim SQLite::SQLite3 nlohmann_json::nlohmann_json)
target_include_directories(storage_tests PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)

# Tools run as child processes (the crash test kills them).
ta_add_test_binary(tools_tests
  SOURCES tools/ingest_crash_test.cpp tools/atlas_cli_test.cpp
  LIBS ta_storage ta_sim)
target_compile_definitions(tools_tests PRIVATE TA_ATLAS_PATH="$<TARGET_FILE:atlas>")
add_dependencies(tools_tests atlas)
