# atlasd: Boost.Asio/Beast transport around the api. The transport is a
# library so that its transport-free parts (connection slots, client
# addresses) have unit tests; main.cpp is the program.
add_library(ta_server STATIC
  http_server.cpp
  connection_slots.cpp
  client_address.cpp
  ingest_workers.cpp
)
target_include_directories(ta_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ta_server
  PUBLIC ta_api Boost::system Threads::Threads
  PRIVATE ta_warnings ta_sanitize)

add_executable(atlasd main.cpp)
target_link_libraries(atlasd PRIVATE ta_server ta_api ta_cli Boost::system Threads::Threads CLI11::CLI11
                                     spdlog::spdlog ta_warnings ta_sanitize)
# The web viewer's bundle (web/, bundled by the `web` target) is served from
# the build folder unless --web-root says otherwise; without TA_BUILD_WEB
# there is no bundle and the default is empty (no viewer, the API as ever).
if(TA_BUILD_WEB)
  target_compile_definitions(atlasd PRIVATE TA_DEFAULT_WEB_ROOT="${CMAKE_BINARY_DIR}/web")
else()
  target_compile_definitions(atlasd PRIVATE TA_DEFAULT_WEB_ROOT="")
endif()
