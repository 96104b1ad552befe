# storage: the atlas in SQLite (and PostgreSQL, issue 24). sqlite3.h, libpq-fe.h
# and Draco stay in src/.
file(GLOB ta_schema_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/*.sql)
set(ta_migrations_cpp ${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.cpp)
add_custom_command(
  OUTPUT ${ta_migrations_cpp}
  COMMAND ${CMAKE_COMMAND} -DMIGRATIONS=${PROJECT_SOURCE_DIR}/schema -DOUTPUT=${ta_migrations_cpp}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${ta_schema_files} ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding schema migrations")
# The push outbox's own migrations (ta/storage/outbox.hpp), numbered apart.
file(GLOB ta_outbox_schema_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/outbox/*.sql)
set(ta_outbox_migrations_cpp ${CMAKE_CURRENT_BINARY_DIR}/outbox_migrations_embedded.cpp)
add_custom_command(
  OUTPUT ${ta_outbox_migrations_cpp}
  COMMAND ${CMAKE_COMMAND} -DMIGRATIONS=${PROJECT_SOURCE_DIR}/schema/outbox
          -DOUTPUT=${ta_outbox_migrations_cpp} -DFUNCTION=outboxMigrations
          -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${ta_outbox_schema_files} ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding the outbox's schema migrations")

# The PostgreSQL twins of the atlas's migrations (storage/src/pg_schema.hpp),
# numbered as schema/'s.
file(GLOB ta_pg_schema_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/pg/*.sql)
set(ta_pg_migrations_cpp ${CMAKE_CURRENT_BINARY_DIR}/pg_migrations_embedded.cpp)
add_custom_command(
  OUTPUT ${ta_pg_migrations_cpp}
  COMMAND ${CMAKE_COMMAND} -DMIGRATIONS=${PROJECT_SOURCE_DIR}/schema/pg
          -DOUTPUT=${ta_pg_migrations_cpp} -DFUNCTION=pgMigrations
          -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${ta_pg_schema_files} ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding the PostgreSQL schema migrations")

# Every .cpp under src/ is part of the library.
file(GLOB ta_storage_sources CONFIGURE_DEPENDS src/*.cpp)
add_library(ta_storage STATIC ${ta_storage_sources} ${ta_migrations_cpp} ${ta_outbox_migrations_cpp}
                               ${ta_pg_migrations_cpp})
target_include_directories(ta_storage PUBLIC include PRIVATE src)
target_compile_definitions(ta_storage PRIVATE TA_VERSION="${PROJECT_VERSION}")
target_link_libraries(ta_storage
  PUBLIC ta_meshing ta_formats ta_terrain ta_traverse ta_geo
  PRIVATE ta_warnings ta_sanitize SQLite::SQLite3 PkgConfig::LIBPQ draco::draco OpenSSL::Crypto zstd::libzstd_shared)
# Build time: the storage files share the SQLite wrapper and the meshing
# headers; unity batches parse them once for several files.
set_target_properties(ta_storage PROPERTIES UNITY_BUILD ${TA_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 6)
