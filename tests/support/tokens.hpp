#pragma once
// Tokens for integration tests, added to an atlas file before atlasd opens it.

#include <catch2/catch.hpp>
#include <string>

#include "ta/storage/atlas.hpp"
#include "ta/storage/tokens.hpp"

namespace ta::test {

// A token of `role` added to the atlas file at `db` (created if missing).
inline std::string addToken(const std::string& db, const std::string& name, storage::Role role) {
  auto atlas = storage::Atlas::open(db);
  REQUIRE(atlas.ok());
  auto token = storage::generateToken();
  REQUIRE(token.ok());
  REQUIRE((*atlas)->addToken(name, role, storage::tokenDigest(*token)).ok());
  return *token;
}

}  // namespace ta::test
