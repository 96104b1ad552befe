# The operators' web viewer (included by the top-level CMakeLists.txt rather
# than added as a subdirectory, so that the output folder holds only the
# bundle): web/src bundled by esbuild (from web/node_modules,
# which `make deps` installs with npm ci) into ${CMAKE_BINARY_DIR}/web, the
# folder atlasd serves at / by default (server/CMakeLists.txt).
find_program(TA_NODE node REQUIRED)
file(GLOB ta_web_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/src/*)
set(ta_web_out ${CMAKE_BINARY_DIR}/web)
add_custom_command(
  OUTPUT ${ta_web_out}/index.html ${ta_web_out}/assets/viewer.js
  COMMAND ${TA_NODE} ${CMAKE_CURRENT_LIST_DIR}/build.mjs --outdir ${ta_web_out}
  DEPENDS ${ta_web_sources}
          ${CMAKE_CURRENT_LIST_DIR}/index.html
          ${CMAKE_CURRENT_LIST_DIR}/build.mjs
          ${CMAKE_CURRENT_LIST_DIR}/package.json
          ${CMAKE_CURRENT_LIST_DIR}/package-lock.json
  COMMENT "Bundling the web viewer into ${ta_web_out}"
  VERBATIM)
add_custom_target(web ALL DEPENDS ${ta_web_out}/index.html ${ta_web_out}/assets/viewer.js)
