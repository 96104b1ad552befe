// Disk full and failing I/O, injected under SQLite by a fault VFS
// (tests/support/fault_vfs.hpp): answered 503 with Retry-After, the atlas
// left as it was (issue 20, finding 8).
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/fault_vfs.hpp"
#include "support/scan_push.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/ingest.hpp"
#include "ta/storage/tokens.hpp"

using namespace ta;
using test::FaultVfs;
using test::WriteFault;

namespace {

// A Service over an atlas file opened through the fault VFS, with a rover's
// token for the simulator's scans.
struct FileHarness {
  explicit FileHarness(const std::string& path) {
    auto opened = storage::Atlas::open(path);
    REQUIRE(opened.ok());
    atlas = std::move(opened).value();
    service = std::make_unique<api::Service>(api::ServiceInfo{"test", path}, *atlas);
    const auto token = storage::generateToken();
    REQUIRE(token.ok());
    REQUIRE(
        atlas->addToken("sim-rover-1", storage::Role::kRover, storage::tokenDigest(*token)).ok());
    rover = *token;
  }

  api::Response push(const Scan& scan) const {
    api::Request req;
    req.method = "PUT";
    req.target = "/v1/scans/" + scan.meta.scan_id.str();
    req.headers = {{"content-type", test::formContentType()}, {"authorization", "Bearer " + rover}};
    req.body = test::scanPushBody(scan);
    return service->handle(req);
  }

  test::FaultVfsScope fault_vfs;  // first: before the atlas opens its connections
  std::unique_ptr<storage::Atlas> atlas;
  std::unique_ptr<api::Service> service;
  std::string rover;
};

}  // namespace

TEST_CASE(
    "a push while the disk is full or failing answers 503 with Retry-After and leaves the atlas "
    "as it was") {
  test::TempDir dir;
  FileHarness h((dir.path() / "a.db").string());
  // Earlier work that must survive: a pushed scan meshed into a submap, and
  // a second submap.
  const Scan first = test::simScan(1, 30, 6, 60, 3000);
  REQUIRE(h.push(first).status == 202);
  auto processed = storage::processNextScan(*h.atlas, {});
  REQUIRE(processed.ok());
  REQUIRE(processed->has_value());
  REQUIRE((*processed)->submap.has_value());
  const storage::SubmapRecord meshed = *(*processed)->submap;
  const storage::SubmapRecord square = test::addSquare(*h.atlas, 2, test::poseAt(5, 5));
  const auto blobOf = [&](SubmapId id) {
    auto blob = h.atlas->submapDraco(id);
    REQUIRE(blob.ok());
    return std::move(blob).value();
  };
  const std::string meshed_blob = blobOf(meshed.id);
  const std::string square_blob = blobOf(square.id);

  const Scan second = test::simScan(2, 20, 10, 0, 3000);
  // No byte at all, a few pages, and most of the scan's transaction: the
  // write fails at its first page, amid its pages, or at the commit.
  for (const WriteFault fault : {WriteFault::kDiskFull, WriteFault::kIoError}) {
    for (const std::size_t allowed_bytes :
         {std::size_t{0}, std::size_t{8192}, std::size_t{40000}}) {
      INFO((fault == WriteFault::kDiskFull ? "disk full" : "I/O error")
           << " after " << allowed_bytes << " bytes");
      api::Response r;
      {
        test::ArmedWriteFault armed(allowed_bytes, fault);
        r = h.push(second);
        // The budget was spent inside the push: what is asserted below is
        // the answer to a write that failed.
        REQUIRE(FaultVfs::failedWrites() > 0);
      }
      const auto body = test::problemOf(r, 503);
      CHECK(body["title"] == "io");
      CHECK(test::headerOf(r, "Retry-After") == std::to_string(api::kStorageRetryAfterS));
      // Nothing of the failed push is in the atlas, and everything before is.
      CHECK(h.atlas->scanRecord(second.meta.scan_id).error().code == ErrorCode::kNotFound);
      auto report = h.atlas->check();
      REQUIRE(report.ok());
      CHECK(report->ok());
      CHECK(report->submaps_checked == 2);
      CHECK(report->scans_checked == 2);  // addSquare queues a tiny raw scan too
      CHECK(blobOf(meshed.id) == meshed_blob);
      CHECK(blobOf(square.id) == square_blob);
      CHECK(h.atlas->submap(meshed.id)->version == meshed.version);
    }
  }
  // Space again: the same push goes through.
  CHECK(h.push(second).status == 202);
  CHECK(h.atlas->scanRecord(second.meta.scan_id)->status == storage::ScanStatus::kQueued);
}
