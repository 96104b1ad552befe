# libFuzzer targets, one per parser that a client or a file reaches, listed
# in targets.txt (with their CI run counts); the README's "Fuzzing" says how
# `make fuzz` and `make fuzz-ci` run them. Each target's seed corpus is
# corpus/<name>/ beside this file.

file(STRINGS targets.txt ta_fuzz_lines REGEX "^fuzz_")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/targets.txt)
foreach(line ${ta_fuzz_lines})
  string(REGEX REPLACE " .*" "" name "${line}")
  string(REGEX REPLACE "^fuzz_" "" stem "${name}")
  add_executable(${name} ${stem}_fuzzer.cpp)
  if(name STREQUAL "fuzz_http_framing")
    # The transport's framing rules sit below the api (server/http_framing.hpp):
    # Beast and that library alone, so this target builds without the rest.
    target_link_libraries(${name} PRIVATE ta_http_framing ta_core ta_warnings ta_sanitize)
  elseif(name STREQUAL "fuzz_mcap" OR name STREQUAL "fuzz_pointcloud2")
    # ROS 2 bags (bag/): that library and the core types alone.
    target_link_libraries(${name} PRIVATE ta_bag ta_core ta_warnings ta_sanitize)
  else()
    # ta_api brings every library below it; the linker takes what the target
    # uses. The api's internal parsers (query.hpp, multipart.hpp,
    # handlers.hpp) are not in its public headers: the fuzzers reach into
    # api/src for them.
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/api/src)
    target_link_libraries(${name} PRIVATE ta_api ta_warnings ta_sanitize)
  endif()
  # libFuzzer's main() and its coverage of the target itself.
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
