# cmake -DINPUT=FILE -DOUTPUT=FILE.cpp -DFUNCTION=NAME -P embed_text.cmake
# Writes a .cpp whose ta::api::NAME() returns FILE's bytes as a
# std::string_view: a raw string literal, so the file stays readable in git
# and needs no converter beyond CMake itself (GCC 12 has no #embed).
file(READ "${INPUT}" text)
set(delimiter "ta_embed")
string(FIND "${text}" ")${delimiter}\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw string delimiter )${delimiter}\"")
endif()
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by api/cmake/embed_text.cmake; do not edit.\n"
  "#include <string_view>\n"
  "namespace ta::api {\n"
  "std::string_view ${FUNCTION}() {\n"
  "  static constexpr std::string_view kText = R\"${delimiter}(${text})${delimiter}\";\n"
  "  return kText;\n"
  "}\n"
  "}  // namespace ta::api\n")
# Only a changed file touches the output, so nothing recompiles needlessly.
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
