// Integration tests of scan pushes: a real atlasd on a loopback port, real
// HTTP, scans from the simulator.
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "draco_codec.hpp"
#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/glb_reader.hpp"
#include "support/http_client.hpp"
#include "support/scan_http.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"
#include "ta/formats/ply.hpp"
#include "ta/sim/campaign.hpp"

using nlohmann::json;

namespace {

using ta::test::awaitScan;
using ta::test::kAtlasd;
using ta::test::pushScan;

// Simulated scans on the flat area, 2 m apart, facing east.
std::vector<ta::Scan> flatScans(int n, std::size_t points, std::uint64_t first_index = 100) {
  std::vector<ta::Scan> scans;
  for (int i = 0; i < n; ++i) {
    scans.push_back(
        ta::test::simScan(first_index + static_cast<std::uint64_t>(i), 8 + 2.0 * i, 6, 0, points));
  }
  return scans;
}

}  // namespace

// Tests not about levels of detail pass --no-levels: they cost about ten
// times the meshing (docs/BENCHMARKS.md), and a shutdown waits for the scan
// being meshed. The first test below keeps them, the path as shipped.
TEST_CASE("scans pushed over HTTP are meshed into submaps that queries and downloads return") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string());
  // Pushed as the rover does, with its own token; read back as an admin.
  const std::string rover = ta::test::addToken((dir.path() / "atlas.db").string(), "sim-rover-1",
                                               ta::storage::Role::kRover);
  ta::test::HttpClient rover_link(server.port(), rover);
  // Three scans of the flat area (for the elevation check) and a campaign.
  auto scans = flatScans(3, 6000);
  for (auto& scan : ta::test::campaignScans(6, 6000, 600)) scans.push_back(std::move(scan));
  for (const auto& scan : scans) {
    const auto r = pushScan(rover_link, scan);
    INFO(r.body);
    REQUIRE(r.status == 202);
    CHECK(r.header("Location") == "/v1/scans/" + scan.meta.scan_id.str());
  }
  // The admin connects now: a connection that sends no request within the
  // server's pending-header timeout (3 s from accept) is closed, and the
  // pushes can take longer than that on a loaded machine.
  ta::test::HttpClient client(server.port(), admin);
  std::vector<std::int64_t> submaps;
  for (const auto& scan : scans) {
    const auto record = awaitScan(client, scan.meta.scan_id);
    INFO(record.dump());
    REQUIRE(record["status"] == "done");
    submaps.push_back(record["submap_id"].get<std::int64_t>());
  }

  // The meshing pool's work shows in the metrics. A worker counts a scan
  // just after its commit, which a reader may see first: wait (bounded).
  ta::test::HttpReply metrics;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    metrics = client.request("GET", "/metrics");
    REQUIRE(metrics.status == 200);
    if (metrics.body.find("ta_ingest_scans_total{outcome=\"stored\"} 9") != std::string::npos)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  } while (std::chrono::steady_clock::now() < deadline);
  CHECK_THAT(metrics.body, Catch::Contains("ta_ingest_scans_total{outcome=\"stored\"} 9"));
  CHECK_THAT(metrics.body, Catch::Contains("ta_meshing_stage_seconds_count{stage=\"decimate\"} 9"));
  CHECK_THAT(metrics.body,
             Catch::Contains(
                 "ta_http_requests_total{route=\"/v1/scans/{}\",method=\"PUT\",status=\"202\"} 9"));
  // Long polls count under their route too.
  CHECK_THAT(metrics.body,
             Catch::Contains(
                 "ta_http_requests_total{route=\"/v1/scans/{}\",method=\"GET\",status=\"200\"}"));
  CHECK_THAT(metrics.body, !Catch::Contains("route=\"none\",method=\"GET\",status=\"200\""));

  // The whole site holds every submap; a strip of the flat area holds
  // exactly those whose own boxes meet it: some, not all.
  const auto all =
      json::parse(client.request("GET", "/v1/submaps?bbox=-100,-100,200,200").body)["submaps"];
  CHECK(all.size() == scans.size());
  std::size_t expected = 0;
  for (const auto& s : all) {
    const auto& b = s["box"];
    if (b["min"][0] <= 12.0 && b["max"][0] >= 8.0 && b["min"][1] <= 7.0 && b["max"][1] >= 5.0)
      ++expected;
  }
  const auto page = client.request("GET", "/v1/submaps?bbox=8,5,12,7");
  REQUIRE(page.status == 200);
  const auto strip = json::parse(page.body)["submaps"];
  CHECK(strip.size() == expected);
  CHECK(strip.size() >= 1);
  CHECK(strip.size() < all.size());

  // Every mesh format decodes, to the submap's own counts.
  const auto submap =
      json::parse(client.request("GET", "/v1/submaps/" + std::to_string(submaps[0])).body);
  const auto triangles = submap["counts"]["triangles"].get<std::size_t>();
  REQUIRE(triangles > 100);
  const std::string mesh_path = "/v1/submaps/" + std::to_string(submaps[0]) + "/mesh?format=";
  {
    const auto ply = client.request("GET", mesh_path + "ply&frame=site");
    REQUIRE(ply.status == 200);
    auto cloud = ta::formats::readPly(ply.body);
    REQUIRE(cloud.ok());
    CHECK(cloud->points_s.size() == submap["counts"]["vertices"].get<std::size_t>());
  }
  {
    const auto draco = client.request("GET", mesh_path + "draco");
    REQUIRE(draco.status == 200);
    auto mesh = ta::storage::decodeDraco(draco.body, "test");
    REQUIRE(mesh.ok());
    CHECK(mesh->triangles.size() == triangles);
  }
  for (const char* format : {"glb", "glb-plain"}) {
    INFO(format);
    const auto glb = client.request("GET", mesh_path + format + "&frame=site");
    REQUIRE(glb.status == 200);
    CHECK(glb.content_type == "model/gltf-binary");
    const auto file = ta::test::readGlb(glb.body);
    CHECK(file.json["asset"]["version"] == "2.0");
    const auto& primitive = ta::test::onlyPrimitive(file);
    if (std::string(format) == "glb") {
      const auto& ext = primitive["extensions"]["KHR_draco_mesh_compression"];
      auto mesh = ta::storage::decodeDraco(
          ta::test::bufferViewBytes(file, ext["bufferView"].get<std::size_t>()), "glb");
      REQUIRE(mesh.ok());
      CHECK(mesh->triangles.size() == triangles);
    } else {
      CHECK(file.json["accessors"][primitive["indices"].get<std::size_t>()]["count"] ==
            3 * triangles);
    }
  }

  // The classification totals count the submaps, each labelled at ingest by
  // the atlas's default model, and the class map covers their ground.
  const auto classes =
      json::parse(client.request("GET", "/v1/classification?bbox=-100,-100,200,200").body);
  CHECK(classes["submaps"] == scans.size());
  CHECK(classes["classes"]["unclassified"]["submaps"] == 0);
  std::size_t labelled = 0;
  double area_m2 = 0;
  for (const char* name : {"flat", "hill", "obstacles"}) {
    labelled += classes["classes"][name]["submaps"].get<std::size_t>();
    area_m2 += classes["classes"][name]["projected_area_m2"].get<double>();
  }
  CHECK(labelled == scans.size());
  CHECK(area_m2 > 10);
  REQUIRE(classes["cells"].is_object());
  CHECK(classes["cells"]["observed_cells"].get<std::size_t>() > 0);

  // The flat area's height, from the submaps, within 2 cm of the truth.
  const auto& site = ta::test::site();
  for (const double x : {11.0, 13.0, 15.0}) {
    const auto r = client.request("GET", "/v1/elevation?x=" + std::to_string(x) + "&y=6");
    REQUIRE(r.status == 200);
    const auto e = json::parse(r.body);
    INFO(e.dump());
    REQUIRE(e["source"] == "submap");
    CHECK(std::abs(e["z_m"].get<double>() - site.heightAt(x, 6)) < 0.02);
  }
}

TEST_CASE("a push retried after a dropped connection is stored once") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string(), {"--no-levels"});
  const auto scan = flatScans(1, 3000).front();
  const std::string body = ta::test::scanPushBody(scan);
  {
    // The link drops halfway through the body: nothing is committed.
    ta::test::HttpClient dropped(server.port(), admin);
    dropped.sendRaw("PUT /v1/scans/" + scan.meta.scan_id.str() +
                    " HTTP/1.1\r\nHost: a\r\nContent-Type: " + ta::test::formContentType() +
                    "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" +
                    body.substr(0, body.size() / 2));
  }
  ta::test::HttpClient client(server.port(), admin);
  const auto first = pushScan(client, scan);
  REQUIRE(first.status == 202);
  // The answer to the retry was lost too: the rover pushes once more.
  const auto again = pushScan(client, scan);
  CHECK(again.status == 202);
  CHECK(json::parse(again.body)["scan_id"] == scan.meta.scan_id.str());
  awaitScan(client, scan.meta.scan_id);
  const auto atlas = json::parse(client.request("GET", "/v1/atlas").body);
  CHECK(atlas["submaps"] == 1);
  CHECK(atlas["scans_done"] == 1);
}

TEST_CASE("every scan answered 202 is processed after atlasd is killed and started again") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  const std::string db = (dir.path() / "atlas.db").string();
  const auto scans = flatScans(6, 20000, 200);
  {
    ta::test::AtlasdProcess server(kAtlasd, db, {"--mesh-workers", "1", "--no-levels"});
    ta::test::HttpClient client(server.port(), admin);
    for (const auto& scan : scans) REQUIRE(pushScan(client, scan).status == 202);
    // Killed with scans queued and one (likely) half-meshed.
    server.stop(SIGKILL);
  }
  ta::test::AtlasdProcess server(kAtlasd, db, {"--no-levels"});
  ta::test::HttpClient client(server.port(), admin);
  for (const auto& scan : scans) {
    const auto record = awaitScan(client, scan.meta.scan_id);
    INFO(record.dump());
    CHECK(record["status"] == "done");
  }
  CHECK(json::parse(client.request("GET", "/v1/atlas").body)["submaps"] == scans.size());
}

TEST_CASE("SIGTERM during ingest exits 0 and leaves the unmeshed scans queued for the next start") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  const std::string db = (dir.path() / "atlas.db").string();
  const auto scans = flatScans(5, 30000, 250);
  {
    ta::test::AtlasdProcess server(kAtlasd, db, {"--mesh-workers", "1", "--no-levels"});
    ta::test::HttpClient client(server.port(), admin);
    for (const auto& scan : scans) REQUIRE(pushScan(client, scan).status == 202);
    const int status = server.stop(SIGTERM);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
  }
  // Nothing was left half-done: every scan is queued or done, none processing.
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    const auto summary = (*atlas)->summary();
    REQUIRE(summary.ok());
    CHECK(summary->scans_processing == 0);
    CHECK(summary->scans_failed == 0);
    CHECK(summary->scans_queued + summary->scans_done == scans.size());
  }
  ta::test::AtlasdProcess server(kAtlasd, db, {"--no-levels"});
  ta::test::HttpClient client(server.port(), admin);
  for (const auto& scan : scans) CHECK(awaitScan(client, scan.meta.scan_id)["status"] == "done");
}

TEST_CASE("queries keep answering while scans are being meshed") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string(), {"--no-levels"});
  const auto scans = flatScans(4, 20000, 300);
  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, failures{0};
  std::thread reader([&] {
    ta::test::HttpClient c(server.port(), admin);
    while (!done) {
      const auto r = c.request("GET", "/v1/submaps?bbox=0,0,60,30&limit=50");
      if (r.status == 200) {
        ++reads;
      } else {
        ++failures;
      }
    }
  });
  ta::test::HttpClient client(server.port(), admin);
  for (const auto& scan : scans) REQUIRE(pushScan(client, scan).status == 202);
  for (const auto& scan : scans) CHECK(awaitScan(client, scan.meta.scan_id)["status"] == "done");
  done = true;
  reader.join();
  CHECK(failures == 0);
  CHECK(reads > 10);
}

TEST_CASE("a full meshing queue answers 503 with Retry-After") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(
      kAtlasd, (dir.path() / "atlas.db").string(),
      {"--ingest-queue-limit", "1", "--mesh-workers", "1", "--no-levels"});
  const auto scans = flatScans(4, 60000, 400);
  // All four at once, each on its own connection: the worker cannot mesh
  // one while the others are still uploading, however slow the build.
  std::vector<ta::test::HttpReply> replies(scans.size());
  {
    std::vector<std::thread> pushers;
    for (std::size_t i = 0; i < scans.size(); ++i) {
      pushers.emplace_back([&, i] {
        ta::test::HttpClient client(server.port(), admin);
        replies[i] = pushScan(client, scans[i]);
      });
    }
    for (auto& t : pushers) t.join();
  }
  int refused = 0;
  for (const auto& r : replies) {
    if (r.status == 503) {
      ++refused;
      CHECK(std::stoi(r.header("Retry-After")) >= 1);
      CHECK(r.content_type == "application/problem+json");
    } else {
      CHECK(r.status == 202);
    }
  }
  // One place and four pushes in quick succession: some must wait.
  CHECK(refused >= 1);
}

TEST_CASE(
    "a second atlasd on the same atlas exits naming the first one's pid, and one started after "
    "a SIGKILL takes the atlas at once") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  const auto secondRun = [&] {
    ta::test::ChildProcess second(kAtlasd, {"--db", db, "--listen", "127.0.0.1:0"},
                                  {ta::test::ChildStderr::kWithStdout, ""});
    std::string output;
    char buf[512];
    while (std::fgets(buf, sizeof buf, second.out())) output += buf;
    const int status = second.wait();
    return std::make_pair(status, output);
  };
  {
    ta::test::AtlasdProcess first(kAtlasd, db);
    const auto [status, output] = secondRun();
    INFO(output);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 1);
    CHECK_THAT(output, Catch::Contains("is in use by another atlasd (atlasd pid " +
                                       std::to_string(first.pid())));
    CHECK_THAT(output, !Catch::Contains("listening"));
    // The first one still answers.
    ta::test::HttpClient client(first.port());
    CHECK(client.request("GET", "/healthz").status == 200);
    first.stop(SIGKILL);
  }
  // The kernel released the lock with the killed process.
  ta::test::AtlasdProcess again(kAtlasd, db);
  ta::test::HttpClient client(again.port());
  CHECK(client.request("GET", "/healthz").status == 200);
  CHECK(again.stop() == 0);
}
