# cmake -DINPUT=default_model.json -DOUTPUT=FILE.cpp -P embed.cmake
# Writes a .cpp whose ta::terrain::defaultTerrainModelText() returns the shipped
# default class model (classify.hpp) as a raw string literal, so the JSON
# stays readable in git; only a changed file touches the output.
file(READ "${INPUT}" text)
set(delimiter "ta_model")
string(FIND "${text}" ")${delimiter}\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw string delimiter )${delimiter}\"")
endif()
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by meshing/terrain/models/embed.cmake; do not edit.\n"
  "#include <string_view>\n"
  "namespace ta::terrain {\n"
  "std::string_view defaultTerrainModelText() {\n"
  "  static constexpr std::string_view kText = R\"${delimiter}(${text})${delimiter}\";\n"
  "  return kText;\n"
  "}\n"
  "}  // namespace ta::terrain\n")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
