# storage: the atlas in SQLite. sqlite3.h and Draco stay in src/.
add_library(ta_storage STATIC
  src/database.cpp
)
target_include_directories(ta_storage PUBLIC include)
target_link_libraries(ta_storage
  PUBLIC ta_meshing
  PRIVATE ta_warnings ta_sanitize SQLite::SQLite3 draco::draco)
