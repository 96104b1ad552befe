# atlasd: Boost.Asio/Beast transport around the api. The transport is a
# library so that its transport-free parts (connection slots, client
# addresses) have unit tests; main.cpp is the program.

# The HTTP/1.1 framing rules: Beast and std only, below the api, so that the
# fuzzer of fuzz/ links them alone (with TA_FUZZ, this is all of server/ that
# is built).
add_library(ta_http_framing STATIC http_framing.cpp)
# GCC 12 under ASan (build-asan) inlines Beast 1.74's parser into feedHeader
# and warns that its boost::optional content length may be used
# uninitialized: boost::optional's known false positive, in Beast's code.
set_source_files_properties(http_framing.cpp PROPERTIES
  COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>")
target_include_directories(ta_http_framing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ta_http_framing PUBLIC Boost::boost Boost::system PRIVATE ta_warnings ta_sanitize)
if(TA_FUZZ)
  # Beast's asserts go to the fuzzer's handler (fuzz/http_framing_fuzzer.cpp),
  # in the library and the fuzzer alike so both expand BOOST_ASSERT the same way.
  target_compile_definitions(ta_http_framing PUBLIC BOOST_ENABLE_ASSERT_HANDLER)
  return()
endif()

add_library(ta_server STATIC
  http_server.cpp
  connection_slots.cpp
  client_address.cpp
  ingest_workers.cpp
  content_coding.cpp
)
target_include_directories(ta_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ta_server
  PUBLIC ta_api ta_http_framing Boost::system Threads::Threads
  PRIVATE ta_warnings ta_sanitize ZLIB::ZLIB)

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
