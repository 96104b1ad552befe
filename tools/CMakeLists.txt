add_executable(atlas
  main.cpp
  simulate.cpp
  mesh.cpp
  scan_files.cpp
  progress.cpp
  ingest.cpp
  worker.cpp
  check.cpp
  copy.cpp
  dem.cpp
  info.cpp
  site.cpp
  levels.cpp
  profile.cpp
  token.cpp
  export.cpp
  compact.cpp
  report.cpp
  svg_plot.cpp
  classify.cpp
  push.cpp
  push_http.cpp
)
target_link_libraries(atlas PRIVATE ta_cli ta_sim ta_storage ta_bag CLI11::CLI11 Threads::Threads ta_warnings ta_sanitize)
# The sanitizer build compiles the commands' own files at -Og: CLI11 2.1 is
# header-only, and at -O2 with ASan its inline code was a quarter of that
# build's compile time. What the commands do runs in the libraries, built at
# the build type's level as everywhere.
if(TA_SANITIZE)
  target_compile_options(atlas PRIVATE -Og)
endif()
# The terrain classes' colours of the report's figures, from the JSON the web
# viewer imports (one home for both): class_colours.hpp, at configure time.
set(ta_class_colours_json ${PROJECT_SOURCE_DIR}/web/src/class_colours.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ta_class_colours_json})
file(READ ${ta_class_colours_json} ta_class_colours)
foreach(ta_class flat hill obstacles unclassified)
  string(JSON TA_COLOUR_${ta_class} ERROR_VARIABLE ta_json_error GET "${ta_class_colours}" ${ta_class})
  if(ta_json_error OR NOT TA_COLOUR_${ta_class} MATCHES "^#[0-9A-Fa-f][0-9A-Fa-f][0-9A-Fa-f][0-9A-Fa-f][0-9A-Fa-f][0-9A-Fa-f]$")
    message(FATAL_ERROR "${ta_class_colours_json}: \"${ta_class}\" must be a colour #RRGGBB ${ta_json_error}")
  endif()
endforeach()
configure_file(class_colours.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/class_colours.hpp @ONLY)
target_include_directories(atlas PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# `atlas push`: HTTP(S) through libcurl (tools/push_http.cpp, its only user),
# and the server's JSON answers.
target_link_libraries(atlas PRIVATE CURL::libcurl nlohmann_json::nlohmann_json)
# Build time: every command file parses CLI11 (header-only) and JSON; unity
# batches parse them once for several files.
set_target_properties(atlas PROPERTIES UNITY_BUILD ${TA_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 6)
