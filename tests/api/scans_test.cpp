#include <atomic>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <thread>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/point_writers.hpp"
#include "support/scan_push.hpp"
#include "ta/api/service.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/formats/xyz.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using nlohmann::json;
using test::problemOf;

namespace {

// An ingest queue the test steers.
struct FakeQueue : api::IngestQueue {
  bool is_full = false;
  int queued = 0;
  bool full() const override { return is_full; }
  int retryAfterSeconds() const override { return 7; }
  void scanQueued() override { ++queued; }
  std::size_t pending() const override { return static_cast<std::size_t>(queued); }
};

struct PushHarness {
  FakeQueue queue;
  test::ApiHarness api{
      api::ServiceOptions{.allow_anonymous_reads = false, .ingest = &queue, .metrics = nullptr}};
  // The simulator's scans come from rover "sim-rover-1".
  std::string rover = api.makeToken("sim-rover-1", storage::Role::kRover);

  api::Response put(const std::string& id, const std::string& body,
                    const std::string& content_type = test::formContentType(),
                    const std::string& bearer = {}) const {
    return api.callAnonymous("PUT", "/v1/scans/" + id,
                             {{"content-type", content_type},
                              {"authorization", "Bearer " + (bearer.empty() ? rover : bearer)}},
                             body);
  }
  api::Response push(const Scan& scan, const std::string& bearer = {}) const {
    return put(scan.meta.scan_id.str(), test::scanPushBody(scan), test::formContentType(), bearer);
  }
  api::Response get(const std::string& target) const { return api::settle(api.get(target)); }
};

}  // namespace

TEST_CASE("a pushed scan is committed as queued and answered 202 with its record") {
  PushHarness h;
  const Scan scan = test::simScan(1, 30, 6, 60, 3000);
  const auto r = h.push(scan);
  INFO(r.body);
  REQUIRE(r.status == 202);
  const auto body = json::parse(r.body);
  CHECK(body["scan_id"] == scan.meta.scan_id.str());
  CHECK(body["status"] == "queued");
  CHECK(body["point_count"] == scan.cloud.points_s.size());
  CHECK(r.headers.at(0) ==
        std::pair<std::string, std::string>{"Location", "/v1/scans/" + scan.meta.scan_id.str()});
  CHECK(h.queue.queued == 1);
  // What was committed is what was sent.
  auto stored = h.api.atlas->loadScan(scan.meta.scan_id);
  REQUIRE(stored.ok());
  CHECK(stored->cloud.points_s == scan.cloud.points_s);
  CHECK(stored->meta.rover_id == scan.meta.rover_id);
}

TEST_CASE("repeating a push answers as the first did, other content under the same id is 409") {
  PushHarness h;
  Scan scan = test::simScan(2, 30, 6, 60, 3000);
  REQUIRE(h.push(scan).status == 202);
  const auto again = h.push(scan);
  CHECK(again.status == 202);
  CHECK(json::parse(again.body)["scan_id"] == scan.meta.scan_id.str());
  CHECK(h.queue.queued == 1);  // no second wake-up, no second scan
  CHECK(h.api.atlas->summary()->scans_queued == 1);

  scan.cloud.points_s[0].x() += 0.01f;
  const auto body = test::problemOf(h.push(scan), 409);
  CHECK(body["field"] == "scan_id");
  CHECK(h.api.atlas->summary()->scans_queued == 1);
}

TEST_CASE("XYZ text is taken as scan points when sent as text") {
  PushHarness h;
  const Scan scan = test::simScan(3, 30, 6, 60, 2000);
  auto parts = test::scanParts(scan);
  parts[1] = {"points", "text/plain", ta::formats::writeXyz(scan.cloud), "scan.xyz"};
  const auto r = h.put(scan.meta.scan_id.str(), test::formBody(parts));
  INFO(r.body);
  REQUIRE(r.status == 202);
  auto stored = h.api.atlas->loadScan(scan.meta.scan_id);
  REQUIRE(stored.ok());
  CHECK(stored->cloud.points_s.size() == scan.cloud.points_s.size());
}

TEST_CASE("PCD and LAS points are recognised by their bytes and taken into the sensor frame") {
  PushHarness h;
  const Scan scan = test::simScan(5, 30, 6, 60, 2000);
  std::vector<Eigen::Vector3d> points_w;
  for (const auto& p : scan.cloud.points_s)
    points_w.push_back(scan.meta.T_WS.apply(p.cast<double>()));
  // PCD in W with the pose as VIEWPOINT; LAS in W (its pose from the meta part).
  test::PcdLayout pcd;
  pcd.viewpoint = scan.meta.T_WS;
  pcd.fields = {{"x", 'F', 8}, {"y", 'F', 8}, {"z", 'F', 8}};
  test::LasLayout las;
  las.minor = 3;
  las.format = 3;
  const std::pair<std::string, std::string> files[] = {{"PCD", test::writePcd(points_w, {}, pcd)},
                                                       {"LAS", test::writeLas(points_w, {}, las)}};
  for (std::size_t k = 0; k < 2; ++k) {
    CAPTURE(files[k].first);
    Scan pushed = scan;
    pushed.meta.scan_id = test::idOf(100 + k);
    auto parts = test::scanParts(pushed);
    parts[1] = {"points", "application/octet-stream", files[k].second, "scan"};
    const auto r = h.put(pushed.meta.scan_id.str(), test::formBody(parts));
    INFO(r.body);
    REQUIRE(r.status == 202);
    auto stored = h.api.atlas->loadScan(pushed.meta.scan_id);
    REQUIRE(stored.ok());
    REQUIRE(stored->cloud.size() == scan.cloud.size());
    double worst = 0;
    for (std::size_t i = 0; i < scan.cloud.size(); ++i)
      worst = std::max(worst, double((stored->cloud.points_s[i] - scan.cloud.points_s[i]).norm()));
    CHECK(worst < 1e-4);  // LAS: half its 0.1 mm scale step per axis
  }
}

TEST_CASE("LAZ and E57 points are refused with 415 naming the format and a conversion") {
  PushHarness h;
  const Scan scan = test::simScan(6, 30, 6, 60, 500);
  std::string laz = test::writeLas({{1, 2, 3}}, {}, test::LasLayout{});
  laz[test::kLasPointFormatAt] = static_cast<char>(0x80);
  const std::pair<std::string, std::string> files[] = {
      {"LAZ", laz}, {"E57", std::string("ASTM-E57\0\0\0\0", 12)}};
  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    auto parts = test::scanParts(scan);
    parts[1] = {"points", "application/octet-stream", bytes, "scan"};
    const auto body = problemOf(h.put(scan.meta.scan_id.str(), test::formBody(parts)), 415);
    CHECK(body["field"] == "points");
    CHECK_THAT(body["detail"].get<std::string>(), Catch::Contains(name) &&
                                                      Catch::Contains("convert it") &&
                                                      Catch::Contains("pdal translate"));
  }
  CHECK(h.api.atlas->summary()->scans_queued == 0);
}

TEST_CASE("a bad push is refused with the status and field that say why, and queues nothing") {
  PushHarness h;
  const Scan scan = test::simScan(4, 30, 6, 60, 2000);
  const std::string id = scan.meta.scan_id.str();
  const auto parts = test::scanParts(scan);
  auto with = [&](std::size_t i, test::FormPart p) {
    auto copy = parts;
    copy[i] = std::move(p);
    return test::formBody(copy);
  };
  Scan other = scan;
  other.meta.scan_id = test::idOf(999);
  struct Case {
    const char* what;
    std::string id, body, content_type;
    int status;
    const char* field;
  };
  const std::vector<Case> cases = {
      {"not a UUID", "not-a-uuid", test::scanPushBody(scan), test::formContentType(), 400,
       "scan_id"},
      {"not multipart", id, "{}", "application/json", 415, "Content-Type"},
      {"no boundary", id, test::scanPushBody(scan), "multipart/form-data", 400, "Content-Type"},
      {"truncated body", id, test::scanPushBody(scan).substr(0, 500), test::formContentType(), 400,
       "body"},
      {"no meta", id, test::formBody({parts[1]}), test::formContentType(), 400, "meta"},
      {"no points", id, test::formBody({parts[0]}), test::formContentType(), 400, "points"},
      {"an unknown part", id, test::formBody({parts[0], parts[1], {"extra", "", "x", ""}}),
       test::formContentType(), 400, "body"},
      {"meta not JSON", id, with(0, {"meta", "application/json", "{not json", ""}),
       test::formContentType(), 400, "meta"},
      {"meta too deep", id, with(0, {"meta", "", std::string(40, '[') + std::string(40, ']'), ""}),
       test::formContentType(), 400, "meta"},
      {"meta id differs", id, test::scanPushBody(other), test::formContentType(), 400,
       "meta.scan_id"},
      {"Draco points", id, with(1, {"points", "application/x-draco", "DRACO\x02\x02", ""}),
       test::formContentType(), 415, "points"},
      {"points of unknown type", id,
       with(1, {"points", "application/octet-stream", "\x01\x02\x03", ""}), test::formContentType(),
       415, "points"},
      {"broken PLY", id,
       with(1, {"points", "", "ply\nformat binary_little_endian 1.0\nelement vertex 99\n", ""}),
       test::formContentType(), 400, "points"},
      {"bad XYZ", id, with(1, {"points", "text/plain", "1 2 x\n", ""}), test::formContentType(),
       400, "points"},
      {"broken PCD", id, with(1, {"points", "", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\n", ""}),
       test::formContentType(), 400, "points"},
      {"broken LAS", id, with(1, {"points", "", "LASF" + std::string(300, '\0'), ""}),
       test::formContentType(), 400, "points"},
  };
  for (const auto& c : cases) {
    INFO(c.what);
    const auto body = problemOf(h.put(c.id, c.body, c.content_type), c.status);
    CHECK_THAT(body["field"].get<std::string>(), Catch::StartsWith(c.field));
  }
  CHECK(h.api.atlas->summary()->scans_queued == 0);
  CHECK(h.queue.queued == 0);
}

TEST_CASE(
    "a push that leaves fewer than 3 points in non-collinear directions after the crop is 422 "
    "naming the reason, and queues nothing") {
  PushHarness h;
  const Scan good = test::simScan(40, 30, 6, 60, 2000);
  auto point = [](double range_m, double az_rad, double el_rad) {
    return Eigen::Vector3f(static_cast<float>(range_m * std::cos(el_rad) * std::cos(az_rad)),
                           static_cast<float>(range_m * std::cos(el_rad) * std::sin(az_rad)),
                           static_cast<float>(range_m * std::sin(el_rad)));
  };
  Scan far = good;
  far.meta.scan_id = test::idOf(41);
  far.cloud.points_s.clear();
  for (int i = 0; i < 100; ++i) far.cloud.points_s.push_back(point(60.0 + i, 0.01 * i, -0.1));
  far.cloud.points_s.push_back(point(10.0, 0.0, -0.1));
  Scan column = good;
  column.meta.scan_id = test::idOf(42);
  column.cloud.points_s.clear();
  for (int i = 0; i < 100; ++i) column.cloud.points_s.push_back(point(10.0, 0.3, -0.005 * i));
  // The sensor's own max_range_m narrows the crop: all of these lie past 20 m.
  Scan narrow = good;
  narrow.meta.scan_id = test::idOf(43);
  narrow.meta.sensor.max_range_m = 20.0;
  narrow.cloud.points_s.clear();
  for (int i = 0; i < 100; ++i) narrow.cloud.points_s.push_back(point(25.0, 0.01 * i, -0.001 * i));
  // Directions on a tilted plane through the sensor: no line in (azimuth,
  // elevation), but no triangle of theirs faces the sensor.
  Scan circle = good;
  circle.meta.scan_id = test::idOf(45);
  circle.cloud.points_s.clear();
  const Eigen::Vector3d v = Eigen::Vector3d(0, 1, 0.6).normalized();
  for (int i = 0; i < 100; ++i) {
    const double t = -0.6 + 0.012 * i;
    circle.cloud.points_s.push_back(
        ((std::cos(t) * Eigen::Vector3d::UnitX() + std::sin(t) * v) * (4.0 + 0.03 * i))
            .cast<float>());
  }
  // Three points seen again and again in only two directions: two points.
  Scan two = good;
  two.meta.scan_id = test::idOf(46);
  two.cloud.points_s.clear();
  for (int i = 0; i < 30; ++i)
    two.cloud.points_s.push_back(point(5.0 + i, i % 2 ? 0.1 : 0.2, -0.1));
  for (const auto& [scan, says] : std::vector<std::pair<Scan, std::string>>{
           {far, "fewer than 3 usable points: 1 of 101 input points usable"},
           {column, "collinear"},
           {narrow, "100 beyond 20 m"},
           {circle, "one plane through the sensor"},
           {two, "fewer than 3"}}) {
    INFO(says);
    const auto body = problemOf(h.push(scan), 422);
    CHECK(body["field"] == "points");
    CHECK(body["title"] == "unprocessable");
    CHECK_THAT(body["detail"].get<std::string>(), Catch::Contains(says));
  }
  CHECK(h.api.atlas->summary()->scans_queued == 0);
  CHECK(h.queue.queued == 0);
  // Far points among enough good ones are the crop's to drop, not a reason to refuse.
  Scan mixed = good;
  mixed.meta.scan_id = test::idOf(44);
  for (int i = 0; i < 50; ++i) mixed.cloud.points_s.push_back(point(70.0, 0.01 * i, 0.0));
  CHECK(h.push(mixed).status == 202);
  // Three points in three directions off one line are enough.
  Scan three = good;
  three.meta.scan_id = test::idOf(47);
  three.cloud.points_s = {point(5.0, 0.1, -0.1), point(6.0, 0.2, -0.1), point(7.0, 0.15, -0.2)};
  CHECK(h.push(three).status == 202);
}

TEST_CASE(
    "a pushed captured_at past 9999-12-31 (9999-12-31T23:59:60Z) or before 1970 is 422 naming "
    "meta.captured_at, and the last millisecond of 9999 is stored as sent") {
  PushHarness h;
  const Scan scan = test::simScan(45, 30, 6, 60, 2000);
  const std::string sent = formats::writeSidecar(scan.meta);
  const std::string when = formatRfc3339(scan.meta.captured_at_ms);
  auto pushAt = [&](const std::string& at) {
    std::string meta = sent;
    meta.replace(meta.find(when), when.size(), at);
    auto parts = test::scanParts(scan);
    parts[0].body = meta;
    return h.put(scan.meta.scan_id.str(), test::formBody(parts));
  };
  for (const char* at :
       {"9999-12-31T23:59:60Z", "1969-12-31T23:59:59Z", "9999-12-31T23:59:59-01:00"}) {
    INFO(at);
    const auto body = problemOf(pushAt(at), 422);
    CHECK(body["field"] == "meta.captured_at");
    CHECK_THAT(body["detail"].get<std::string>(), Catch::Contains(at));
  }
  CHECK(h.api.atlas->summary()->scans_queued == 0);
  const auto r = pushAt("9999-12-31T23:59:59.999Z");
  INFO(r.body);
  REQUIRE(r.status == 202);
  CHECK(json::parse(r.body)["captured_at"] == "9999-12-31T23:59:59.999Z");
  // Read back as a worker reads it: the stored sidecar parses to the same time.
  auto stored = h.api.atlas->loadScan(scan.meta.scan_id);
  REQUIRE(stored.ok());
  CHECK(stored->meta.captured_at_ms == formats::kMaxCapturedAtMs);
}

TEST_CASE("a rover pushes only its own scans, an admin pushes any, an operator or no token none") {
  PushHarness h;
  const Scan scan = test::simScan(8, 30, 6, 60, 2000);
  const std::string other_rover = h.api.makeToken("rover-2", storage::Role::kRover);
  CHECK(problemOf(h.push(scan, other_rover), 403)["field"] == "meta.rover_id");
  CHECK(problemOf(h.push(scan, h.api.token), 403)["field"] == "authorization");  // the operator
  const auto anonymous =
      h.api.callAnonymous("PUT", "/v1/scans/" + scan.meta.scan_id.str(),
                          {{"content-type", test::formContentType()}}, test::scanPushBody(scan));
  problemOf(anonymous, 401);
  CHECK(h.api.atlas->summary()->scans_queued == 0);
  // A relabelled token of the same rover pushes for it too.
  CHECK(h.push(scan, h.api.makeToken("sim-rover-1@2027-03", storage::Role::kRover)).status == 202);
  const Scan second = test::simScan(9, 32, 6, 60, 2000);
  CHECK(h.push(second, h.api.makeToken("ground-admin", storage::Role::kAdmin)).status == 202);
  CHECK(h.api.atlas->summary()->scans_queued == 2);
}

TEST_CASE(
    "a full meshing queue answers 503 with Retry-After, except to a retry of an accepted scan") {
  PushHarness h;
  const Scan first = test::simScan(5, 30, 6, 60, 2000);
  REQUIRE(h.push(first).status == 202);
  h.queue.is_full = true;
  const Scan second = test::simScan(6, 32, 6, 60, 2000);
  const auto refused = h.push(second);
  problemOf(refused, 503);
  CHECK(refused.headers.at(0) == std::pair<std::string, std::string>{"Retry-After", "7"});
  CHECK(h.api.atlas->summary()->scans_queued == 1);
  CHECK(h.push(first).status == 202);
}

TEST_CASE("waiting on a scan answers once a worker has stored its submap") {
  PushHarness h;
  const Scan scan = test::simScan(7, 30, 6, 60, 3000);
  REQUIRE(h.push(scan).status == 202);
  const std::string target = "/v1/scans/" + scan.meta.scan_id.str();

  // No wait: the record as it is.
  CHECK(json::parse(h.get(target).body)["status"] == "queued");
  // A short wait with nobody meshing ends at its deadline, still queued.
  const auto waited = h.get(target + "?wait_ms=150");
  CHECK(waited.status == 200);
  CHECK(json::parse(waited.body)["status"] == "queued");

  std::thread worker([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    auto done = storage::processNextScan(*h.api.atlas, storage::IngestParams{});
    REQUIRE(done.ok());
  });
  const auto r = h.get(target + "?wait_ms=60000");
  worker.join();
  REQUIRE(r.status == 200);
  const auto body = json::parse(r.body);
  CHECK(body["status"] == "done");
  CHECK(body["submap_id"].is_number_integer());
  CHECK(problemOf(h.get(target + "?wait_ms=60001"), 400)["field"] == "wait_ms");
}

TEST_CASE("a push with t = [1e308, 0, 0] is a 400 naming meta.pose.t and stores nothing") {
  PushHarness h;
  Scan scan = test::simScan(21, 30, 6, 60, 2000);
  scan.meta.T_WS.translation_m = {1e308, 0, 0};
  const auto body = problemOf(h.push(scan), 400);
  CHECK(body["field"] == "meta.pose.t");
  CHECK(h.api.atlas->summary()->scans_queued == 0);
  CHECK(h.queue.queued == 0);
  CHECK_FALSE(h.api.atlas->loadScan(scan.meta.scan_id).ok());
}

TEST_CASE("a pushed quaternion of norm 1.0005 is stored renormalised, one of norm 1.01 is 400") {
  PushHarness h;
  Scan scan = test::simScan(22, 30, 6, 60, 2000);
  const Eigen::Quaterniond q = scan.meta.T_WS.rotation.normalized();
  scan.meta.T_WS.rotation.coeffs() = q.coeffs() * 1.0005;
  REQUIRE(h.push(scan).status == 202);
  const auto stored = h.api.atlas->loadScan(scan.meta.scan_id);
  REQUIRE(stored.ok());
  CHECK(stored->meta.T_WS.rotation.norm() == Approx(1.0).margin(1e-12));
  CHECK(stored->meta.T_WS.rotation.angularDistance(q) < 1e-9);

  Scan far = test::simScan(23, 30, 6, 60, 2000);
  far.meta.T_WS.rotation.coeffs() = far.meta.T_WS.rotation.normalized().coeffs() * 1.01;
  CHECK(problemOf(h.push(far), 400)["field"] == "meta.pose.q");
  CHECK(h.api.atlas->summary()->scans_queued == 1);
}

TEST_CASE("a pushed covariance with a NaN or not symmetric is a 400 naming meta.pose.covariance") {
  PushHarness h;
  Scan scan = test::simScan(24, 30, 6, 60, 2000);
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  c(0, 1) = 0.001;  // c(1, 0) stays 0
  scan.meta.T_WS.covariance = c;
  CHECK(problemOf(h.push(scan), 400)["field"] == "meta.pose.covariance");
  c(1, 0) = 0.001;
  c(4, 4) = std::numeric_limits<double>::quiet_NaN();  // a JSON writer sends null
  scan.meta.T_WS.covariance = c;
  CHECK_THAT(problemOf(h.push(scan), 400)["field"].get<std::string>(),
             Catch::StartsWith("meta.pose.covariance"));
  CHECK(h.api.atlas->summary()->scans_queued == 0);
}

TEST_CASE("GET /v1/scans lists records by status and rover a page at a time, a rover its own") {
  PushHarness h;
  for (std::uint64_t n = 1; n <= 5; ++n) {
    const Scan scan = test::tinyScan(n, Pose::identity(), n <= 3 ? "sim-rover-1" : "rover-2");
    REQUIRE(h.api.atlas->enqueueScan(scan, 1).ok());
  }
  auto claimed = h.api.atlas->claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  REQUIRE(h.api.atlas->failScan(test::idOf(1), "too few points").ok());
  const auto ids = [](const api::Response& r) {
    REQUIRE(r.status == 200);
    std::vector<std::string> out;
    const auto body = json::parse(r.body);
    for (const auto& s : body["scans"]) out.push_back(s["scan_id"]);
    return out;
  };
  const std::string reader = h.api.token;
  CHECK(ids(h.api.getAs(reader, "/v1/scans")).size() == 5);
  const auto failed = json::parse(h.api.getAs(reader, "/v1/scans?status=failed").body);
  REQUIRE(failed["scans"].size() == 1);
  CHECK(failed["scans"][0]["error"] == "too few points");
  CHECK(failed["next_cursor"].is_null());
  CHECK(ids(h.api.getAs(reader, "/v1/scans?rover_id=rover-2")) ==
        std::vector<std::string>{test::idOf(4).str(), test::idOf(5).str()});
  // Two pages of two, then the last one.
  const auto first = json::parse(h.api.getAs(reader, "/v1/scans?limit=2").body);
  REQUIRE(first["next_cursor"].is_string());
  const auto second = json::parse(
      h.api.getAs(reader, "/v1/scans?limit=2&cursor=" + first["next_cursor"].get<std::string>())
          .body);
  CHECK(second["scans"][0]["scan_id"] == test::idOf(3).str());
  const auto third = json::parse(
      h.api.getAs(reader, "/v1/scans?limit=2&cursor=" + second["next_cursor"].get<std::string>())
          .body);
  CHECK(third["scans"].size() == 1);
  CHECK(third["next_cursor"].is_null());
  // A rover sees its own scans, and none of another rover's.
  CHECK(ids(h.api.getAs(h.rover, "/v1/scans")) ==
        std::vector<std::string>{test::idOf(1).str(), test::idOf(2).str(), test::idOf(3).str()});
  CHECK(ids(h.api.getAs(h.rover, "/v1/scans?rover_id=rover-2")).empty());
  CHECK(ids(h.api.getAs(h.rover, "/v1/scans?status=failed")) ==
        std::vector<std::string>{test::idOf(1).str()});
  // Bad filters name themselves.
  for (const auto& [target, field] :
       std::vector<std::pair<std::string, std::string>>{{"/v1/scans?status=lost", "status"},
                                                        {"/v1/scans?rover_id=a%20b", "rover_id"},
                                                        {"/v1/scans?limit=0", "limit"},
                                                        {"/v1/scans?limit=1001", "limit"},
                                                        {"/v1/scans?cursor=abc", "cursor"},
                                                        {"/v1/scans?colour=red", "colour"}}) {
    INFO(target);
    CHECK(problemOf(h.api.getAs(reader, target), 400)["field"] == field);
  }
}

namespace {

// POST /v1/scans/{id}/remesh as the harness's admin.
api::Response remesh(const test::ApiHarness& api, const std::string& admin, const ScanId& id,
                     const std::string& body = {}) {
  std::vector<std::pair<std::string, std::string>> headers = {{"authorization", "Bearer " + admin}};
  if (!body.empty()) headers.emplace_back("content-type", "application/json");
  return api.callAnonymous("POST", "/v1/scans/" + id.str() + "/remesh", headers, body);
}

}  // namespace

TEST_CASE(
    "POST /v1/scans/{id}/remesh meshes a kept raw scan again through the queue with the body's "
    "parameters, replacing its submap and keeping its edited pose") {
  PushHarness h;
  const std::string admin = h.api.makeToken("admin-1", storage::Role::kAdmin);
  const Scan scan = test::simScan(50, 30, 6, 60, 3000);
  REQUIRE(h.push(scan).status == 202);
  auto first = storage::processNextScan(*h.api.atlas, storage::IngestParams{});
  REQUIRE(first.ok());
  REQUIRE((*first)->submap.has_value());
  const SubmapId old_id = (*first)->submap->id;
  // An operator's pose edit, which the remesh must not undo.
  Pose moved = scan.meta.T_WS;
  moved.translation_m.x() += 0.5;
  REQUIRE(h.api.atlas->updateSubmapPose(old_id, moved, std::nullopt).ok());

  const auto r =
      remesh(h.api, admin, scan.meta.scan_id, R"({"target_ratio": 0.5, "max_error_m": 0.03})");
  INFO(r.body);
  REQUIRE(r.status == 202);
  CHECK(json::parse(r.body)["status"] == "queued");
  CHECK(test::headerOf(r, "Location") == "/v1/scans/" + scan.meta.scan_id.str());
  CHECK(h.queue.queued == 2);  // the push and the remesh each woke the pool
  // The old submap serves until the new one is stored.
  CHECK(h.api.atlas->submap(old_id).ok());
  // Queued already: a second remesh waits for this one.
  CHECK(problemOf(remesh(h.api, admin, scan.meta.scan_id), 409)["field"] == "scan_id");

  auto second = storage::processNextScan(*h.api.atlas, storage::IngestParams{});
  REQUIRE(second.ok());
  REQUIRE(second->has_value());
  REQUIRE((*second)->submap.has_value());
  const auto& now = *(*second)->submap;
  CHECK(now.target_ratio == 0.5);
  CHECK(now.max_error_m == 0.03);
  CHECK(now.T_WS.translation_m.isApprox(moved.translation_m));
  // The same submap at its next version (the pose edit made 2): a cached
  // ETag of the old mesh does not match the new one.
  CHECK(now.id == old_id);
  CHECK(now.version == 3);
  CHECK(h.api.atlas->summary()->submaps == 1);
  const auto record = json::parse(h.get("/v1/scans/" + scan.meta.scan_id.str()).body);
  CHECK(record["status"] == "done");
  CHECK(record["submap_id"] == now.id.value);
}

TEST_CASE("a deleted submap is rebuilt by a remesh with the pool's parameters of today") {
  PushHarness h;
  const std::string admin = h.api.makeToken("admin-1", storage::Role::kAdmin);
  const Scan scan = test::simScan(51, 30, 6, 60, 3000);
  REQUIRE(h.push(scan).status == 202);
  auto first = storage::processNextScan(*h.api.atlas, storage::IngestParams{});
  REQUIRE(first.ok());
  REQUIRE((*first)->submap.has_value());
  REQUIRE(h.api.atlas->deleteSubmap((*first)->submap->id, std::nullopt).ok());
  REQUIRE(h.api.atlas->summary()->submaps == 0);

  REQUIRE(remesh(h.api, admin, scan.meta.scan_id).status == 202);
  storage::IngestParams today;
  today.meshing.decimation.target_ratio = 0.7;
  auto rebuilt = storage::processNextScan(*h.api.atlas, today);
  REQUIRE(rebuilt.ok());
  REQUIRE(rebuilt->has_value());
  REQUIRE((*rebuilt)->submap.has_value());
  CHECK((*rebuilt)->submap->target_ratio == 0.7);
  CHECK((*rebuilt)->submap->T_WS.translation_m.isApprox(scan.meta.T_WS.translation_m));
  CHECK(h.api.atlas->summary()->submaps == 1);
}

TEST_CASE("a bad remesh is refused naming the field, and changes nothing") {
  PushHarness h;
  const std::string admin = h.api.makeToken("admin-1", storage::Role::kAdmin);
  const Scan scan = test::simScan(52, 30, 6, 60, 2000);
  REQUIRE(h.push(scan).status == 202);
  // Queued, not yet meshed: 409.
  CHECK(problemOf(remesh(h.api, admin, scan.meta.scan_id), 409)["field"] == "scan_id");
  REQUIRE(storage::processNextScan(*h.api.atlas, storage::IngestParams{}).ok());
  const auto before = h.api.atlas->scanRecord(scan.meta.scan_id);
  REQUIRE(before.ok());
  REQUIRE(before->status == storage::ScanStatus::kDone);

  CHECK(problemOf(remesh(h.api, admin, test::idOf(404)), 404)["field"] == "scan_id");
  CHECK(problemOf(h.api.callAnonymous("POST", "/v1/scans/not-a-uuid/remesh",
                                      {{"authorization", "Bearer " + admin}}),
                  400)["field"] == "scan_id");
  for (const auto& [body, field] : std::vector<std::pair<std::string, std::string>>{
           {R"({"target_ratio": 1.5})", "target_ratio"},
           {R"({"max_error_m": -1})", "max_error_m"},
           {R"({"max_range_m": "far"})", "max_range_m"},
           {R"({"max_error": 0.01})", "max_error"},
           {R"([0.5])", "body"},
           {"{not json", "body"}}) {
    INFO(body);
    CHECK(problemOf(remesh(h.api, admin, scan.meta.scan_id, body), 400)["field"] == field);
  }
  problemOf(h.api.callAnonymous(
                "POST", "/v1/scans/" + scan.meta.scan_id.str() + "/remesh",
                {{"authorization", "Bearer " + admin}, {"content-type", "text/plain"}}, "{}"),
            415);
  const auto after = h.api.atlas->scanRecord(scan.meta.scan_id);
  REQUIRE(after.ok());
  CHECK(after->status == storage::ScanStatus::kDone);
  CHECK(after->submap == before->submap);
  // A full meshing queue answers 503 with Retry-After, as a push does.
  h.queue.is_full = true;
  const auto busy = remesh(h.api, admin, scan.meta.scan_id);
  problemOf(busy, 503);
  CHECK(test::headerOf(busy, "Retry-After") == "7");
}
