#pragma once
// An atlas's submaps and their decoded meshes, by capture time: what the
// ingest tests compare between an input and its twin in another format
// (bag scan ids are UUIDv5 of the bag, so not those of the sidecars).

#include <algorithm>
#include <catch2/catch.hpp>
#include <string>
#include <utility>
#include <vector>

#include "ta/storage/atlas.hpp"

namespace ta::test {

struct Stored {
  std::vector<storage::SubmapRecord> submaps;
  std::vector<Mesh> meshes;
};

inline Stored storedIn(const std::string& db) {
  auto atlas = storage::Atlas::open(db);
  REQUIRE(atlas.ok());
  auto page = (*atlas)->querySubmaps({});
  REQUIRE(page.ok());
  Stored out;
  out.submaps = page->submaps;
  std::sort(out.submaps.begin(), out.submaps.end(),
            [](const auto& a, const auto& b) { return a.captured_at_ms < b.captured_at_ms; });
  for (const auto& s : out.submaps) {
    auto mesh = (*atlas)->submapMesh(s.id);
    REQUIRE(mesh.ok());
    out.meshes.push_back(std::move(*mesh));
  }
  return out;
}

}  // namespace ta::test
