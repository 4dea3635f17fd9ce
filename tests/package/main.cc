// A program outside the vmap tree, built against the installed CMake package: it creates a map,
// reopens it and prints its schema version.
#include <cstdio>

#include "libmap/store/map_store.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  vmap::OpenOptions create;
  create.create_if_missing = true;
  auto s = vmap::MapStore::Open(argv[1], create);
  if (!s.ok()) {
    std::printf("%s\n", s.status().ToString().c_str());
    return 1;
  }
  std::printf("schema %d of %d\n", (*s)->schema_version(), vmap::LatestSchemaVersion());
  return (*s)->schema_version() == vmap::LatestSchemaVersion() ? 0 : 1;
}
