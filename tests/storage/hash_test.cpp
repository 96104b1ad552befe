#include "hash.hpp"

#include <catch2/catch.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace {

using ta::storage::sha256;
using ta::storage::toHex;

}  // namespace

TEST_CASE("sha256 gives the FIPS 180-4 digests of the empty string and of abc") {
  CHECK(toHex(sha256("")) == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(toHex(sha256("abc")) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(toHex(sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")) ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST_CASE("sha256 hashes every byte of a string_view, embedded zeros included") {
  const std::string with_zero("a\0b", 3);
  CHECK(sha256(with_zero) != sha256("ab"));
  CHECK(sha256(std::string_view(with_zero).substr(0, 1)) == sha256("a"));
}

TEST_CASE("toHex prints 64 lower-case digits, most significant byte first") {
  ta::storage::Sha256Digest d{};
  d[0] = 0xAB;
  d[31] = 0x01;
  const std::string hex = toHex(d);
  REQUIRE(hex.size() == 64);
  CHECK(hex.substr(0, 2) == "ab");
  CHECK(hex.substr(62) == "01");
  CHECK(hex.substr(2, 60) == std::string(60, '0'));
}

TEST_CASE("incremental Sha256 equals the one-shot digest however the input is split") {
  std::string message;
  for (int i = 0; i < 1000; ++i) message.push_back(static_cast<char>((i * 131 + 7) & 0xff));
  const auto expected = sha256(message);
  for (const std::size_t piece : {std::size_t{1}, std::size_t{3}, std::size_t{63}, std::size_t{64},
                                  std::size_t{65}, std::size_t{999}, std::size_t{1000}}) {
    ta::storage::Sha256 h;
    for (std::size_t at = 0; at < message.size(); at += piece)
      h.update(std::string_view(message).substr(at, piece));
    INFO("pieces of " << piece);
    CHECK(h.finish() == expected);
  }
}

TEST_CASE("Sha256 starts over after finish, and empty updates change nothing") {
  ta::storage::Sha256 h;
  h.update("");
  CHECK(toHex(h.finish()) == toHex(sha256("")));
  h.update("a");
  h.update("");
  h.update("bc");
  CHECK(h.finish() == sha256("abc"));
  h.update("abc");
  CHECK(h.finish() == sha256("abc"));
}

TEST_CASE("a moved Sha256 carries its state") {
  ta::storage::Sha256 a;
  a.update("ab");
  ta::storage::Sha256 b(std::move(a));
  b.update("c");
  CHECK(b.finish() == sha256("abc"));
  ta::storage::Sha256 c;
  c.update("zzz");
  c = std::move(b);
  c.update("abc");
  CHECK(c.finish() == sha256("abc"));
}

TEST_CASE("fieldsSha256 frames each field, so moved bytes, a NULL and an empty field differ") {
  using ta::storage::fieldsSha256;
  using Fields = std::vector<std::optional<std::string_view>>;
  const auto ab_c = fieldsSha256(Fields{"ab", "c"});
  CHECK(ab_c == fieldsSha256(Fields{"ab", "c"}));
  CHECK(ab_c != fieldsSha256(Fields{"a", "bc"}));
  CHECK(ab_c != fieldsSha256(Fields{"abc"}));
  CHECK(fieldsSha256(Fields{std::nullopt}) != fieldsSha256(Fields{""}));
  CHECK(fieldsSha256(Fields{std::nullopt, "x"}) != fieldsSha256(Fields{"x", std::nullopt}));
  // One field is not that field's plain SHA-256 (its frame comes first).
  CHECK(fieldsSha256(Fields{"abc"}) != ta::storage::sha256("abc"));
}
