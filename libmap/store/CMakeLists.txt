# The schema migrations in schema/NNN_*.sql are compiled into the library.
file(GLOB VMAP_SQL_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/[0-9][0-9][0-9]_*.sql)
set(VMAP_MIGRATIONS_CC ${CMAKE_CURRENT_BINARY_DIR}/migrations.cc)
string(REPLACE ";" "|" VMAP_SQL_ARG "${VMAP_SQL_FILES}")
add_custom_command(
  OUTPUT ${VMAP_MIGRATIONS_CC}
  COMMAND ${CMAKE_COMMAND} -DOUT=${VMAP_MIGRATIONS_CC} "-DSQL_FILES=${VMAP_SQL_ARG}"
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedSql.cmake
  DEPENDS ${VMAP_SQL_FILES} ${PROJECT_SOURCE_DIR}/cmake/EmbedSql.cmake
  COMMENT "Embedding schema migrations"
  VERBATIM)

vmap_add_module(store
  SOURCES sqlite_map_store.cc ${VMAP_MIGRATIONS_CC}
  HEADERS map_store.h
  PUBLIC_LIBS vmap_core
  PRIVATE_LIBS SQLite::SQLite3)
target_compile_definitions(vmap_store PRIVATE VMAP_VERSION="${PROJECT_VERSION}")

vmap_add_test(vmap_store_test SOURCES map_store_test.cc LIBS vmap_store SQLite::SQLite3)
