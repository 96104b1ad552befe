// Streamed answers over a live atlasd (api::BodyStream): a region mesh as
// PLY or OBJ and a DEM as an ESRI ASCII grid are sent as HTTP/1.1 chunks of
// bounded size, never whole, and their bytes are the export writers'.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <string>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/raw_socket.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/http.hpp"
#include "ta/formats/esri_grid.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/export.hpp"
#include "ta/storage/ingest.hpp"

namespace {

struct RawReply {
  std::string head;                 // status line and fields, up to the blank line
  std::string body;                 // de-chunked when chunked
  std::vector<std::size_t> chunks;  // the chunk sizes, the last (0) excluded
  bool chunked = false;
};

// Sends `request` and reads until the server closes (the request asks it
// to); a chunked body is checked chunk by chunk and joined. A HEAD answer
// has the fields of its GET and no body at all.
RawReply exchange(unsigned short port, const std::string& request) {
  ta::test::RawSocket socket("127.0.0.1", port);
  REQUIRE(socket.send(request));
  std::string raw;
  for (bool closed = false; !closed;) {
    const std::string got = socket.receive(std::chrono::seconds(30), closed);
    if (got.empty() && !closed) FAIL("no answer within 30 s");
    raw += got;
  }
  RawReply reply;
  const auto end = raw.find("\r\n\r\n");
  REQUIRE(end != std::string::npos);
  reply.head = raw.substr(0, end + 2);
  std::string rest = raw.substr(end + 4);
  reply.chunked = reply.head.find("\r\nTransfer-Encoding: chunked\r\n") != std::string::npos;
  if (!reply.chunked || request.starts_with("HEAD ")) {
    reply.body = rest;
    return reply;
  }
  std::size_t at = 0;
  while (true) {
    const auto line_end = rest.find("\r\n", at);
    REQUIRE(line_end != std::string::npos);
    const std::size_t size = std::strtoul(rest.substr(at, line_end - at).c_str(), nullptr, 16);
    at = line_end + 2;
    if (size == 0) {
      CHECK(rest.substr(at) == "\r\n");  // no trailer, nothing after the last chunk
      break;
    }
    REQUIRE(at + size + 2 <= rest.size());
    reply.body.append(rest, at, size);
    CHECK(rest.substr(at + size, 2) == "\r\n");
    reply.chunks.push_back(size);
    at += size + 2;
  }
  return reply;
}

std::string get(const std::string& target, const char* version = "HTTP/1.1") {
  return "GET " + target + " " + version + "\r\nHost: atlas\r\nConnection: close\r\n\r\n";
}

}  // namespace

TEST_CASE(
    "atlasd streams a region mesh as PLY or OBJ and a DEM as ASC in chunks of bounded size, the "
    "export writers' bytes, close-delimited to an HTTP/1.0 client") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  std::string ply, obj;
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    for (std::uint64_t i = 0; i < 4; ++i) {
      const auto scan = ta::test::simScan(700 + i, 8 + 4.0 * static_cast<double>(i), 8, 30, 15000);
      REQUIRE((*atlas)->enqueueScan(scan, 1).ok());
      auto outcome = ta::storage::processNextScan(**atlas, {});
      REQUIRE(outcome.ok());
      REQUIRE(*outcome);
    }
    ta::storage::RegionQuery q;
    q.box = ta::storage::Box3::of2d(0, 0, 30, 30);
    auto mesh = ta::storage::exportRegionMesh(**atlas, q, false);
    REQUIRE(mesh.ok());
    const std::vector<std::string> comments = {"terrain-atlas region 0,0,30,30",
                                               "frame W (site: x east, y north, z up, metres)",
                                               std::to_string(mesh->submaps.size()) + " submaps"};
    auto p = ta::storage::encodeExportMesh(*mesh, ta::storage::ExportFormat::kPly, comments);
    auto o = ta::storage::encodeExportMesh(*mesh, ta::storage::ExportFormat::kObj, comments);
    REQUIRE(p.ok());
    REQUIRE(o.ok());
    ply = *p;
    obj = *o;
  }
  // Several pieces each: the test is about what happens past one.
  REQUIRE(ply.size() > 3 * ta::api::kBodyPieceBytes);
  ta::test::AtlasdProcess server(ta::test::kAtlasd, db, {"--allow-anonymous-reads"});

  for (const auto& [format, expected] : {std::pair{"ply", &ply}, std::pair{"obj", &obj}}) {
    INFO(format);
    const auto r = exchange(server.port(),
                            get("/v1/region/mesh?bbox=0,0,30,30&format=" + std::string(format)));
    INFO(r.head);
    REQUIRE(r.head.starts_with("HTTP/1.1 200"));
    CHECK(r.chunked);
    CHECK(r.head.find("Content-Length") == std::string::npos);
    CHECK(r.head.find("\r\nETag: \"") != std::string::npos);
    CHECK(r.body == *expected);
    // The server held a piece at a time: no chunk past a piece and a row.
    CHECK(r.chunks.size() >= expected->size() / ta::api::kBodyPieceBytes);
    for (const auto size : r.chunks) CHECK(size <= ta::api::kBodyPieceBytes + 256);
  }

  // HTTP/1.0 has no chunks: the body runs to the close.
  const auto old =
      exchange(server.port(), get("/v1/region/mesh?bbox=0,0,30,30&format=ply", "HTTP/1.0"));
  INFO(old.head);
  REQUIRE(old.head.starts_with("HTTP/1.1 200"));
  CHECK_FALSE(old.chunked);
  CHECK(old.head.find("Connection: close") != std::string::npos);
  CHECK(old.body == ply);

  // HEAD: the same header, no body.
  const auto head = exchange(server.port(),
                             "HEAD /v1/region/mesh?bbox=0,0,30,30&format=obj HTTP/1.1\r\nHost: "
                             "atlas\r\nConnection: close\r\n\r\n");
  CHECK(head.head.starts_with("HTTP/1.1 200"));
  CHECK(head.chunked);
  CHECK(head.body.empty());

  // The DEM as ASC: chunked, and writeEsriAscii's text of the fused DEM.
  const auto asc =
      exchange(server.port(), get("/v1/region/dem?bbox=0,0,30,30&cell_m=0.1&format=asc"));
  INFO(asc.head);
  REQUIRE(asc.head.starts_with("HTTP/1.1 200"));
  CHECK(asc.chunked);
  CHECK(asc.chunks.size() > 4);
  for (const auto size : asc.chunks) CHECK(size <= ta::api::kBodyPieceBytes + 17 * 300);
  auto atlas = ta::storage::Atlas::open(db);
  REQUIRE(atlas.ok());
  const auto fused = ta::storage::fuseDem(**atlas, {0, 0, 30, 30, 0.1});
  REQUIRE(fused.ok());
  CHECK(asc.body == ta::formats::writeEsriAscii(fused->grid));
  CHECK(asc.body.starts_with("ncols 300\nnrows 300\n"));
}
