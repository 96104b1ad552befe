include(Catch)

# Catch2's main is compiled once and shared by every test binary.
add_library(ta_catch_main OBJECT support/catch_main.cpp)
target_compile_options(ta_catch_main PRIVATE $<$<CONFIG:RelWithDebInfo,Release>:-O1>)
target_link_libraries(ta_catch_main PUBLIC Catch2::Catch2)

# The independent surface sampler (support/surface_sampler.hpp) measures the
# code under test; it is not under test itself. Built at the build type's
# level and without the sanitizers: compiled with the test code's -O1 and
# ASan it was most of the sanitizer build's slowest test.
add_library(ta_test_sampler STATIC support/surface_sampler.cpp)
target_include_directories(ta_test_sampler PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ta_test_sampler PUBLIC ta_core PRIVATE ta_warnings)

function(ta_add_test_binary name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} $<TARGET_OBJECTS:ta_catch_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ta_warnings ta_sanitize ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Build time: test files are mostly Catch2 and JSON templates. Unity batches
  # parse those headers once for several files, and the test code itself is
  # built at -O1 (the code under test keeps -O2); together they cut the tests'
  # compile time by about two thirds.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ${TA_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 5)
  target_compile_options(${name} PRIVATE $<$<CONFIG:RelWithDebInfo,Release>:-O1>)
  catch_discover_tests(${name} TEST_PREFIX "${name}: " PROPERTIES TIMEOUT 600)
endfunction()

ta_add_test_binary(meshing_tests
  SOURCES
    meshing/result_test.cpp
    meshing/time_test.cpp
    meshing/sidecar_test.cpp
    meshing/ply_test.cpp
    meshing/xyz_test.cpp
    meshing/pcd_test.cpp
    meshing/las_test.cpp
    meshing/point_files_test.cpp
    meshing/mesh_test.cpp
    meshing/triangulate_test.cpp
    meshing/shadow_test.cpp
    meshing/decimate_test.cpp
    meshing/statistics_test.cpp
    meshing/statistics_fields_test.cpp
    meshing/pipeline_test.cpp
    meshing/robustness_mesh_scan_test.cpp
    meshing/robustness_decimate_test.cpp
    meshing/surface_distance_test.cpp
    meshing/classify_test.cpp
    meshing/triangulate_parts_test.cpp
    meshing/measure_test.cpp
    meshing/dem_grid_test.cpp
    meshing/esri_grid_test.cpp
    meshing/bounds_test.cpp
    meshing/surface_proof_test.cpp
    meshing/surface_campaign_test.cpp
    meshing/levels_test.cpp
    meshing/height_grid_test.cpp
    meshing/cost_test.cpp
    meshing/route_test.cpp
    meshing/routes_sim_test.cpp
    meshing/classes_test.cpp
  LIBS ta_meshing ta_formats ta_terrain ta_traverse ta_sim ta_test_sampler
       nlohmann_json::nlohmann_json)
# pcd_test reads PCD files PCL wrote (meshing/pcl_fixtures/make_fixtures.sh).
target_compile_definitions(meshing_tests PRIVATE
  TA_PCL_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/meshing/pcl_fixtures")
# triangulate_parts_test forces the part count (meshing/pipeline/src/triangulate_detail.hpp).
target_include_directories(meshing_tests PRIVATE ${PROJECT_SOURCE_DIR}/meshing/pipeline/src)

ta_add_test_binary(sim_tests
  SOURCES
    sim/site_test.cpp
    sim/lidar_test.cpp
    sim/campaign_test.cpp
    sim/cell_truth_test.cpp
  LIBS ta_sim)

ta_add_test_binary(api_tests
  SOURCES api/router_test.cpp api/auth_test.cpp api/submaps_test.cpp api/elevation_test.cpp api/atlas_info_test.cpp
          api/scans_test.cpp api/multipart_test.cpp api/metrics_test.cpp api/submap_json_cache_test.cpp
          api/ogc_test.cpp api/openapi_test.cpp
          api/admin_test.cpp api/classification_test.cpp api/glb_test.cpp
          api/static_files_test.cpp api/dem_test.cpp api/admission_test.cpp
          api/storage_faults_test.cpp support/fault_vfs.cpp api/region_test.cpp api/tiles_test.cpp
          api/traverse_test.cpp
  LIBS ta_api ta_storage ta_sim SQLite::SQLite3 nlohmann_json::nlohmann_json)
# The parsers' rejection tests and the auth test reach the module's private
# headers (multipart.hpp, auth.hpp).
target_include_directories(api_tests PRIVATE ${PROJECT_SOURCE_DIR}/api/src)
# The HTTP GLB through tests/js/check_glb.mjs (the Khronos glTF validator and
# Draco's decoder), as the tools' export tests check the CLI's.
find_program(TA_NODE node REQUIRED)
# The site's CRS in the region GeoTIFF and the OGC answers, read by GDAL
# (gdal-bin): gdalinfo and ogrinfo.
find_program(TA_GDALINFO gdalinfo REQUIRED)
find_program(TA_OGRINFO ogrinfo REQUIRED)
target_compile_definitions(api_tests PRIVATE TA_NODE_PATH="${TA_NODE}"
                                             TA_JS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/js"
                                             TA_GDALINFO_PATH="${TA_GDALINFO}"
                                             TA_OGRINFO_PATH="${TA_OGRINFO}"
                                             TA_TESTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# api/openapi.json against the OpenAPI 3.1 schema, with Debian's python3 and
# python3-jsonschema (the Makefile installs it); named under api_tests so
# `ctest -R api_tests` runs it too.
find_program(TA_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME "api_tests: api/openapi.json validates against the OpenAPI 3.1 schema"
  COMMAND ${TA_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/api/validate_openapi.py
          ${PROJECT_SOURCE_DIR}/api/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/api/openapi-3.1-schema.json)

ta_add_test_binary(server_tests
  SOURCES server/health_test.cpp server/ingest_test.cpp server/bad_requests_test.cpp server/auth_test.cpp
          server/framing_test.cpp server/connection_slots_test.cpp server/client_address_test.cpp
          server/hostile_clients_test.cpp server/slow_clients_test.cpp server/http_framing_test.cpp
          server/content_coding_test.cpp server/streaming_test.cpp server/workers_test.cpp
          server/long_poll_test.cpp
          support/http_client.cpp
  LIBS ZLIB::ZLIB ta_server ta_storage ta_sim SQLite::SQLite3 nlohmann_json::nlohmann_json Boost::system
       Threads::Threads)
# workers_test runs `atlas worker` processes beside atlasd.
target_compile_definitions(server_tests PRIVATE TA_ATLASD_PATH="$<TARGET_FILE:atlasd>"
                                                TA_ATLAS_PATH="$<TARGET_FILE:atlas>")
# Meshes fetched over HTTP are decoded with storage's own Draco decoder.
target_include_directories(server_tests PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)
add_dependencies(server_tests atlasd atlas)

# A GIS client against a live atlasd: GDAL's ogrinfo (gdal-bin) reads the OGC
# API - Features pages.
add_test(NAME "integration: GDAL's ogrinfo reads the submaps through the OGC API - Features pages"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/ogrinfo_test.sh $<TARGET_FILE:atlas> $<TARGET_FILE:atlasd>)
set_tests_properties("integration: GDAL's ogrinfo reads the submaps through the OGC API - Features pages"
  PROPERTIES TIMEOUT 300)
# The README's push, read and OGC examples as a reader pastes them, against
# an atlasd that needs tokens.
add_test(NAME "integration: the README's push, read and GIS examples run as written on an atlas that needs tokens"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/server/readme_test.sh ${PROJECT_SOURCE_DIR}
          $<TARGET_FILE:atlas> $<TARGET_FILE:atlasd>)
set_tests_properties("integration: the README's push, read and GIS examples run as written on an atlas that needs tokens"
  PROPERTIES TIMEOUT 300)

# Storage tests may reach the module's private headers (codec, migrations).
file(GLOB ta_storage_test_sources CONFIGURE_DEPENDS storage/*_test.cpp)
ta_add_test_binary(storage_tests
  SOURCES ${ta_storage_test_sources} support/fault_vfs.cpp support/pg_cluster.cpp
  LIBS ta_storage ta_sim ta_test_sampler SQLite::SQLite3 PkgConfig::LIBPQ
       nlohmann_json::nlohmann_json)
target_include_directories(storage_tests PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)
# The PostgreSQL tests' throwaway clusters start from a copy of one kept here
# (support/pg_cluster.hpp).
target_compile_definitions(storage_tests PRIVATE TA_PG_TEMPLATE_ROOT="${CMAKE_BINARY_DIR}/pg_templates"
                                                 TA_TESTS_WITH_PG)
# The storage suite on PostgreSQL: the test cases tagged [backends] run a
# second time with TA_TEST_BACKEND=postgresql, their atlases in databases of a
# throwaway cluster (tests/storage/fixtures.hpp).
catch_discover_tests(storage_tests TEST_SPEC "[backends]" TEST_PREFIX "storage_tests (postgresql): "
  PROPERTIES TIMEOUT 1800 ENVIRONMENT "TA_TEST_BACKEND=postgresql")

# Tools run as child processes (the crash test kills them).
ta_add_test_binary(tools_tests
  SOURCES tools/ingest_crash_test.cpp tools/atlas_cli_test.cpp tools/classify_cli_test.cpp
          tools/compact_cli_test.cpp tools/compact_crash_test.cpp tools/report_test.cpp
          tools/svg_plot_test.cpp tools/readers_cli_test.cpp tools/bag_cli_test.cpp
          tools/push_cli_test.cpp tools/campaign_formats_test.cpp tools/pg_atlasd_test.cpp
          tools/copy_cli_test.cpp tools/pg_multiprocess_test.cpp
          support/pg_cluster.cpp support/http_client.cpp ${PROJECT_SOURCE_DIR}/tools/svg_plot.cpp
  LIBS ta_storage ta_sim SQLite::SQLite3 zstd::libzstd_shared Threads::Threads
       OpenSSL::SSL OpenSSL::Crypto PkgConfig::LIBPQ Boost::system nlohmann_json::nlohmann_json)
target_compile_definitions(tools_tests PRIVATE TA_PG_TEMPLATE_ROOT="${CMAKE_BINARY_DIR}/pg_templates"
                                               TA_TESTS_WITH_PG)
# push_cli_test runs atlas push against a live atlasd behind a proxy of its own.
target_compile_definitions(tools_tests PRIVATE TA_ATLAS_PATH="$<TARGET_FILE:atlas>"
                                               TA_ATLASD_PATH="$<TARGET_FILE:atlasd>")
# The report's plot writer is tested as a unit (tools/svg_plot.hpp).
target_include_directories(tools_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools ${CMAKE_BINARY_DIR}/tools/generated)
# The PostgreSQL tests reach the atlas's listening connections through
# storage's own wrapper (pg_database.hpp).
target_include_directories(tools_tests PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)
target_compile_definitions(tools_tests PRIVATE
  TA_CLASS_COLOURS_JSON="${PROJECT_SOURCE_DIR}/web/src/class_colours.json")
add_dependencies(tools_tests atlas atlasd)

# atlas export and dem import, and the tests' LAS files, read back by
# third-party readers: node runs tests/js/check_glb.mjs (gltf-validator,
# draco3d) and check_las.mjs (@loaders.gl/las; `make deps` installs them with
# npm ci), GDAL's gdalinfo and gdal_translate (gdal-bin).
find_program(TA_NODE node REQUIRED)
find_program(TA_GDALINFO gdalinfo REQUIRED)
find_program(TA_GDAL_TRANSLATE gdal_translate REQUIRED)
target_sources(tools_tests PRIVATE tools/export_test.cpp)
target_link_libraries(tools_tests PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(tools_tests PRIVATE TA_NODE_PATH="${TA_NODE}" TA_JS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/js"
                                               TA_GDALINFO_PATH="${TA_GDALINFO}"
                                               TA_GDAL_TRANSLATE_PATH="${TA_GDAL_TRANSLATE}")
# The PostgreSQL atlas read by GDAL's PG: driver as QGIS reads it
# (tools/pg_gis_test.cpp): ogrinfo, ogr2ogr, and curl for atlasd's answer.
find_program(TA_OGR2OGR ogr2ogr REQUIRED)
find_program(TA_CURL curl REQUIRED)
target_sources(tools_tests PRIVATE tools/pg_gis_test.cpp)
target_compile_definitions(tools_tests PRIVATE TA_OGRINFO_PATH="${TA_OGRINFO}"
                                               TA_OGR2OGR_PATH="${TA_OGR2OGR}"
                                               TA_CURL_PATH="${TA_CURL}")
target_sources(meshing_tests PRIVATE meshing/merge_test.cpp)

# The web viewer end to end: a live atlasd with a simulated campaign, the page
# in Debian's headless chromium driven by playwright-core (web/node_modules);
# screenshots in ${CMAKE_BINARY_DIR}/web-test.
# Needs the bundle: left out without TA_BUILD_WEB.
if(TA_BUILD_WEB)
  add_test(NAME "integration: the web viewer shows the atlas in headless Chromium"
    COMMAND ${TA_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer_test.mjs
            --atlas $<TARGET_FILE:atlas> --atlasd $<TARGET_FILE:atlasd>
            --web-root ${CMAKE_BINARY_DIR}/web --node-modules ${PROJECT_SOURCE_DIR}/web/node_modules
            --push ${PROJECT_SOURCE_DIR}/tools/push_campaign.sh --out ${CMAKE_BINARY_DIR}/web-test)
  set_tests_properties("integration: the web viewer shows the atlas in headless Chromium" PROPERTIES TIMEOUT 600)
  # The site's terrain from 3D Tiles: 3d-tiles-renderer in the viewer, tiles of
  # several levels (a small --tile-max-triangles), no errors.
  add_test(NAME "integration: the web viewer draws the site's terrain from 3D Tiles in headless Chromium"
    COMMAND ${TA_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/tiles_test.mjs
            --atlas $<TARGET_FILE:atlas> --atlasd $<TARGET_FILE:atlasd>
            --web-root ${CMAKE_BINARY_DIR}/web --node-modules ${PROJECT_SOURCE_DIR}/web/node_modules
            --push ${PROJECT_SOURCE_DIR}/tools/push_campaign.sh --out ${CMAKE_BINARY_DIR}/tiles-test)
  set_tests_properties("integration: the web viewer draws the site's terrain from 3D Tiles in headless Chromium"
    PROPERTIES TIMEOUT 300)
endif()
add_test(NAME "web: the viewer's DEM and class-map readers, pose headings, class colours, mesh cache and poll (node --test)"
  COMMAND ${TA_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer_units_test.mjs)

# ROS 2 bags (bag/): the readers and decoders on bags and messages written by
# @mcap/core and @foxglove/cdr (tests/js/write_bag.mjs).
ta_add_test_binary(bag_tests
  SOURCES bag/messages_test.cpp bag/pose_track_test.cpp bag/bag_files_test.cpp
  LIBS ta_bag SQLite::SQLite3 zstd::libzstd_shared nlohmann_json::nlohmann_json)
target_compile_definitions(bag_tests PRIVATE TA_NODE_PATH="${TA_NODE}" TA_JS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/js")
