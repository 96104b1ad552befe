#include "ta/storage/tokens.hpp"

#include <catch2/catch.hpp>
#include <set>
#include <string>

#include "hash.hpp"

using namespace ta;

TEST_CASE("generated tokens have the ta_ prefix, 43 base64url characters and never repeat") {
  std::set<std::string> seen;
  for (int i = 0; i < 200; ++i) {
    auto token = storage::generateToken();
    REQUIRE(token.ok());
    CHECK(token->size() == storage::kTokenLength);
    CHECK(token->rfind("ta_", 0) == 0);
    CHECK(storage::looksLikeToken(*token));
    CHECK(storage::containsToken(*token));
    CHECK(seen.insert(*token).second);
  }
}

TEST_CASE("a token's digest is the SHA-256 of its text") {
  CHECK(storage::tokenDigest("abc") == storage::sha256("abc"));
  CHECK(storage::toHex(storage::tokenDigest("abc")) ==
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST_CASE("looksLikeToken refuses every other shape") {
  const std::string good = "ta_" + std::string(43, 'A');
  CHECK(storage::looksLikeToken(good));
  CHECK(storage::looksLikeToken("ta_" + std::string(21, '-') + std::string(22, '_')));
  CHECK_FALSE(storage::looksLikeToken(""));
  CHECK_FALSE(storage::looksLikeToken(good.substr(0, 45)));
  CHECK_FALSE(storage::looksLikeToken(good + "A"));
  CHECK_FALSE(storage::looksLikeToken("tb_" + std::string(43, 'A')));
  CHECK_FALSE(storage::looksLikeToken("TA_" + std::string(43, 'A')));
  CHECK_FALSE(storage::looksLikeToken("ta_" + std::string(42, 'A') + "="));
  CHECK_FALSE(storage::looksLikeToken("ta_" + std::string(42, 'A') + "+"));
}

TEST_CASE("containsToken finds a whole token at a word start and nothing else") {
  const std::string t = "ta_" + std::string(43, 'x');
  CHECK(storage::containsToken("/v1/scans/" + t));
  CHECK(storage::containsToken("?rover=" + t + "&limit=3"));
  CHECK(storage::containsToken(t + "%zz"));
  CHECK_FALSE(storage::containsToken("beta_" + std::string(43, 'x')));  // inside a word
  CHECK_FALSE(storage::containsToken(t + "x"));                         // one too long
  CHECK_FALSE(storage::containsToken(t.substr(0, 45)));                 // one too short
  CHECK_FALSE(storage::containsToken("?rover=ta_rover-1"));
}

TEST_CASE("redactTokens hides whole and truncated tokens and keeps the rest of the line") {
  const std::string t = "ta_" + std::string(43, 'x');
  CHECK(storage::redactTokens("path=/v1/scans/" + t + " status=400") ==
        "path=/v1/scans/ta_<redacted> status=400");
  CHECK(storage::redactTokens("/a/" + t.substr(0, 25)) == "/a/ta_<redacted>");
  CHECK(storage::redactTokens(t + "/" + t) == "ta_<redacted>/ta_<redacted>");
  CHECK(storage::redactTokens("/v1/submaps?rover=ta_rover-1") == "/v1/submaps?rover=ta_rover-1");
  CHECK(storage::redactTokens("beta_" + std::string(43, 'x')) == "beta_" + std::string(43, 'x'));
  CHECK(storage::redactTokens("") == "");
}

TEST_CASE("token names are a rover id with an optional @label") {
  CHECK(storage::validTokenName("rover-1"));
  CHECK(storage::validTokenName("ops.alice_2"));
  CHECK(storage::validTokenName("rover-1@2027-03"));
  CHECK(storage::validTokenName(std::string(64, 'a')));
  CHECK_FALSE(storage::validTokenName(""));
  CHECK_FALSE(storage::validTokenName(std::string(65, 'a')));
  CHECK_FALSE(storage::validTokenName("rover 1"));
  CHECK_FALSE(storage::validTokenName("rover/1"));
  CHECK_FALSE(storage::validTokenName("r\xc3\xb6ver"));
  CHECK_FALSE(storage::validTokenName("@label"));
  CHECK_FALSE(storage::validTokenName("rover-1@"));
  CHECK_FALSE(storage::validTokenName("rover-1@a@b"));

  CHECK(storage::tokenRoverId("rover-1") == "rover-1");
  CHECK(storage::tokenRoverId("rover-1@2027-03") == "rover-1");
}
