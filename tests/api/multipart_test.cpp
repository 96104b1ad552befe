#include "multipart.hpp"

#include <catch2/catch.hpp>

#include "support/scan_push.hpp"

using namespace ta;
using namespace ta::api;

TEST_CASE("a multipart/form-data body splits into its named parts, binary content intact") {
  const std::string binary("\0\r\n--not-the-boundary\r\n\xff", 24);
  const std::string body =
      test::formBody({{"meta", "application/json", "{\"a\": 1}", ""},
                      {"points", "Application/Octet-Stream; x=1", binary, "s.ply"}});
  auto boundary = multipartBoundary("multipart/form-data; boundary=" + test::kFormBoundary);
  REQUIRE(boundary.ok());
  auto parts = parseMultipart(body, *boundary);
  REQUIRE(parts.ok());
  REQUIRE(parts->size() == 2);
  CHECK((*parts)[0].name == "meta");
  CHECK((*parts)[0].content_type == "application/json");
  CHECK((*parts)[0].body == "{\"a\": 1}");
  CHECK((*parts)[1].name == "points");
  CHECK((*parts)[1].filename == "s.ply");
  CHECK((*parts)[1].content_type == "application/octet-stream");
  CHECK((*parts)[1].body == binary);
}

TEST_CASE("a multipart boundary may be quoted and the body may carry a preamble") {
  auto boundary = multipartBoundary("Multipart/Form-Data ; charset=utf-8; Boundary=\"a b'c\"");
  // A space is not among the characters we take (curl and browsers never send one).
  CHECK_FALSE(boundary.ok());
  boundary = multipartBoundary("multipart/form-data; charset=utf-8; boundary=\"abc\"");
  REQUIRE(boundary.ok());
  CHECK(*boundary == "abc");
  const std::string body =
      "ignored preamble\r\n--abc\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\nv\r\n--abc--";
  auto parts = parseMultipart(body, "abc");
  REQUIRE(parts.ok());
  REQUIRE(parts->size() == 1);
  CHECK((*parts)[0].body == "v");
  CHECK((*parts)[0].content_type.empty());
}

TEST_CASE("the multipart parser rejects every malformed body with an error naming it") {
  const std::string ok_part = "--b\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\nv\r\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"empty body", ""},
      {"no boundary at all", "just text"},
      {"truncated: no closing delimiter", ok_part},
      {"truncated inside a part", "--b\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\nval"},
      {"headers never end", "--b\r\nContent-Disposition: form-data; name=\"x\"\r\n"},
      {"no Content-Disposition", "--b\r\nContent-Type: text/plain\r\n\r\nv\r\n--b--"},
      {"not form-data", "--b\r\nContent-Disposition: attachment; name=\"x\"\r\n\r\nv\r\n--b--"},
      {"no name", "--b\r\nContent-Disposition: form-data; filename=\"f\"\r\n\r\nv\r\n--b--"},
      {"unterminated quote", "--b\r\nContent-Disposition: form-data; name=\"x\r\n\r\nv\r\n--b--"},
      {"header without colon", "--b\r\nContent-Disposition form-data\r\n\r\nv\r\n--b--"},
      {"duplicate names", ok_part + ok_part + "--b--"},
      {"garbage after delimiter",
       "--bXY\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\nv\r\n--b--"},
  };
  for (const auto& [what, body] : cases) {
    INFO(what);
    auto parts = parseMultipart(body, "b");
    REQUIRE_FALSE(parts.ok());
    CHECK(parts.error().code == ErrorCode::kInvalid);
    CHECK_THAT(parts.error().where, Catch::StartsWith("body"));
  }
  std::string many;
  for (int i = 0; i < 9; ++i)
    many +=
        "--b\r\nContent-Disposition: form-data; name=\"p" + std::to_string(i) + "\"\r\n\r\nv\r\n";
  CHECK_FALSE(parseMultipart(many + "--b--", "b").ok());
}

TEST_CASE("only multipart/form-data with a well-formed boundary is taken") {
  CHECK(multipartBoundary("application/json").error().code == ErrorCode::kUnsupported);
  CHECK(multipartBoundary("").error().code == ErrorCode::kUnsupported);
  CHECK(multipartBoundary("multipart/form-data").error().code == ErrorCode::kInvalid);
  CHECK(multipartBoundary("multipart/form-data; boundary=").error().code == ErrorCode::kInvalid);
  CHECK(multipartBoundary("multipart/form-data; boundary=" + std::string(71, 'a')).error().code ==
        ErrorCode::kInvalid);
  CHECK(multipartBoundary("multipart/form-data; boundary=a{b").error().where == "Content-Type");
}
