// gzip for JSON answers (server/content_coding.hpp): the coding rules, and a
// live atlasd answering compressed JSON whose weak tag still gives 304.
#include "content_coding.hpp"

#include <zlib.h>

#include <catch2/catch.hpp>
#include <string>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/http_client.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

namespace {

std::string gunzip(const std::string& bytes) {
  z_stream z{};
  REQUIRE(inflateInit2(&z, 15 + 16) == Z_OK);
  std::string out(bytes.size() * 20 + 1024, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(bytes.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = inflate(&z, Z_FINISH);
  out.resize(out.size() - z.avail_out);
  inflateEnd(&z);
  REQUIRE(rc == Z_STREAM_END);
  return out;
}

}  // namespace

TEST_CASE("Accept-Encoding takes gzip by name or by star unless its q is 0") {
  using ta::server::acceptsGzip;
  CHECK(acceptsGzip("gzip"));
  CHECK(acceptsGzip("br, GZIP;q=0.5"));
  CHECK(acceptsGzip("x-gzip"));
  CHECK(acceptsGzip("*"));
  CHECK_FALSE(acceptsGzip(""));
  CHECK_FALSE(acceptsGzip("identity"));
  CHECK_FALSE(acceptsGzip("gzip;q=0"));
  CHECK_FALSE(acceptsGzip("*, gzip;q=0"));
  CHECK_FALSE(acceptsGzip("gzip;q=nonsense"));
  CHECK_FALSE(acceptsGzip("*;q=0"));
  CHECK(ta::server::gzipsMediaType("application/problem+json"));
  CHECK(ta::server::gzipsMediaType("application/geo+json; charset=utf-8"));
  CHECK_FALSE(ta::server::gzipsMediaType("model/gltf-binary"));
}

TEST_CASE("atlasd gzips JSON when asked, with a weak ETag that still answers 304, and only then") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    ta::storage::SiteAnchor site;
    site.latitude_deg = 18.4447;
    site.longitude_deg = 77.4508;
    REQUIRE((*atlas)->setSite(site).ok());
  }
  ta::test::AtlasdProcess server(ta::test::kAtlasd, db, {"--allow-anonymous-reads"});
  ta::test::HttpClient client(server.port());
  const auto plain = client.request("GET", "/v1/site");
  REQUIRE(plain.status == 200);
  CHECK(plain.header("content-encoding").empty());
  CHECK(plain.header("vary") == "Accept-Encoding");
  REQUIRE(plain.body.size() >= ta::server::kMinGzipBytes);
  const std::string strong = plain.header("etag");
  REQUIRE_FALSE(strong.empty());

  const auto packed = client.request("GET", "/v1/site", {}, {{"Accept-Encoding", "gzip, br"}});
  REQUIRE(packed.status == 200);
  CHECK(packed.header("content-encoding") == "gzip");
  CHECK(packed.body.size() < plain.body.size());
  CHECK(gunzip(packed.body) == plain.body);
  CHECK(packed.header("etag") == "W/" + strong);
  const auto again =
      client.request("GET", "/v1/site", {},
                     {{"Accept-Encoding", "gzip"}, {"If-None-Match", packed.header("etag")}});
  CHECK(again.status == 304);
  CHECK(again.body.empty());

  const auto refused = client.request("GET", "/v1/site", {}, {{"Accept-Encoding", "gzip;q=0"}});
  CHECK(refused.header("content-encoding").empty());
  CHECK(refused.body == plain.body);
  // Not JSON: never compressed.
  const auto text = client.request("GET", "/metrics", {}, {{"Accept-Encoding", "gzip"}});
  CHECK(text.header("content-encoding").empty());
}
