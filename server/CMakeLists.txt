# atlasd: Boost.Asio/Beast transport around the api.
add_executable(atlasd
  main.cpp
  http_server.cpp
  ingest_workers.cpp
)
target_link_libraries(atlasd PRIVATE ta_api Boost::system Threads::Threads CLI11::CLI11
                                     spdlog::spdlog ta_warnings ta_sanitize)
