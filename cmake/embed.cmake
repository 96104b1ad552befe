# Text files compiled into our binaries as C++ raw string literals (GCC 12
# has no #embed), so each file stays readable in git and needs no converter
# beyond CMake. The one script for every embedded file; run with cmake -P:
#
#   -DINPUT=FILE -DOUTPUT=OUT.cpp -DNAMESPACE=ta::api -DFUNCTION=openApiDocument
#       OUT.cpp defines `std::string_view NAMESPACE::FUNCTION()` returning
#       FILE's bytes (api/openapi.json, meshing/terrain/models/default_model.json).
#   -DMIGRATIONS=DIR -DOUTPUT=OUT.cpp [-DFUNCTION=outboxMigrations]
#       OUT.cpp defines ta::storage::migrations() (storage/src/migrations.hpp),
#       or the FUNCTION named, from DIR/NNNN_*.sql, which must be numbered
#       1, 2, 3... without gaps (schema/ for the atlas, schema/outbox/ for
#       the push outbox, schema/pg/ for the atlas on PostgreSQL).
#
# A file that holds the literal's closing delimiter )ta_embed" is refused.
# OUT.cpp is only rewritten when its text changes, so nothing recompiles
# needlessly.
cmake_minimum_required(VERSION 3.25)

set(ta_embed_delimiter "ta_embed")

# Sets `var` to FILE's bytes as a raw string literal.
function(ta_embed_literal var file)
  file(READ "${file}" text)
  string(FIND "${text}" ")${ta_embed_delimiter}\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${file} contains the raw string delimiter )${ta_embed_delimiter}\"")
  endif()
  set(${var} "R\"${ta_embed_delimiter}(${text})${ta_embed_delimiter}\"" PARENT_SCOPE)
endfunction()

if(NOT OUTPUT)
  message(FATAL_ERROR "cmake/embed.cmake: -DOUTPUT=FILE.cpp is required")
endif()

if(MIGRATIONS)
  if(NOT FUNCTION)
    set(FUNCTION migrations)
  endif()
  file(GLOB files "${MIGRATIONS}/[0-9][0-9][0-9][0-9]_*.sql")
  list(SORT files)
  set(body "")
  set(expected 1)
  foreach(f IN LISTS files)
    get_filename_component(name "${f}" NAME)
    string(SUBSTRING "${name}" 0 4 num)
    math(EXPR num "${num}")
    if(NOT num EQUAL expected)
      message(FATAL_ERROR "schema migrations must be numbered 1, 2, 3...: ${name} is not ${expected}")
    endif()
    math(EXPR expected "${expected} + 1")
    ta_embed_literal(sql "${f}")
    string(APPEND body "  {${num}, \"${name}\", ${sql}},\n")
  endforeach()
  string(CONCAT cpp
    "// Generated from ${MIGRATIONS}/*.sql by cmake/embed.cmake; do not edit.\n"
    "#include \"migrations.hpp\"\n"
    "\n"
    "namespace ta::storage {\n"
    "\n"
    "const std::vector<Migration>& ${FUNCTION}() {\n"
    "  static const std::vector<Migration> kMigrations = {\n"
    "${body}  };\n"
    "  return kMigrations;\n"
    "}\n"
    "\n"
    "}  // namespace ta::storage\n")
else()
  if(NOT INPUT OR NOT NAMESPACE OR NOT FUNCTION)
    message(FATAL_ERROR "cmake/embed.cmake: -DINPUT, -DNAMESPACE and -DFUNCTION are required (or -DMIGRATIONS)")
  endif()
  ta_embed_literal(literal "${INPUT}")
  string(CONCAT cpp
    "// Generated from ${INPUT} by cmake/embed.cmake; do not edit.\n"
    "#include <string_view>\n"
    "namespace ${NAMESPACE} {\n"
    "std::string_view ${FUNCTION}() {\n"
    "// clang's -Wpedantic warns about literals over 65536 characters (the\n"
    "// minimum the standard asks compilers to take); gcc and clang take more.\n"
    "#pragma GCC diagnostic push\n"
    "#pragma GCC diagnostic ignored \"-Woverlength-strings\"\n"
    "  static constexpr std::string_view kText = ${literal};\n"
    "#pragma GCC diagnostic pop\n"
    "  return kText;\n"
    "}\n"
    "}  // namespace ${NAMESPACE}\n")
endif()

file(WRITE "${OUTPUT}.tmp" "${cpp}")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
