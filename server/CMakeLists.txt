# atlasd: Boost.Asio/Beast transport around the api.
add_executable(atlasd
  main.cpp
  http_server.cpp
  ingest_workers.cpp
)
target_link_libraries(atlasd PRIVATE ta_api ta_cli Boost::system Threads::Threads CLI11::CLI11
                                     spdlog::spdlog ta_warnings ta_sanitize)
# The web viewer's bundle (web/, bundled by the `web` target) is served from
# the build folder unless --web-root says otherwise; without TA_BUILD_WEB
# there is no bundle and the default is empty (no viewer, the API as ever).
if(TA_BUILD_WEB)
  target_compile_definitions(atlasd PRIVATE TA_DEFAULT_WEB_ROOT="${CMAKE_BINARY_DIR}/web")
else()
  target_compile_definitions(atlasd PRIVATE TA_DEFAULT_WEB_ROOT="")
endif()
