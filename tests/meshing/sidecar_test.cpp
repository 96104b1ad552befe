#include "ta/formats/sidecar.hpp"

#include <catch2/catch.hpp>

#include "ta/formats/json_limits.hpp"

namespace {

const char* kGood = R"({
  "scan_id": "3f2b8c1e-0d4a-4e5b-9c6d-7e8f9a0b1c2d",
  "rover_id": "rover-1",
  "captured_at": "2026-12-12T14:13:43.250Z",
  "pose": {"t": [10.5, 4.25, 0.75], "q": [0.9238795325112867, 0, 0, 0.3826834323650898]},
  "sensor": {"model": "ilris-3d", "mast_height_m": 0.6, "hfov_deg": 40, "vfov_deg": 30},
  "future_field": {"ignored": true}
})";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  return text;
}

}  // namespace

TEST_CASE("a sidecar parses into scan metadata with defaults for missing sensor fields") {
  const auto meta = ta::formats::parseSidecar(kGood);
  REQUIRE(meta.ok());
  CHECK(meta->scan_id.str() == "3f2b8c1e-0d4a-4e5b-9c6d-7e8f9a0b1c2d");
  CHECK(meta->rover_id == "rover-1");
  CHECK(meta->captured_at_ms == 1797084823250);
  CHECK(meta->T_WS.translation_m.y() == 4.25);
  CHECK(meta->T_WS.rotation.z() == Approx(0.3826834323650898));
  CHECK(meta->sensor.mast_height_m == 0.6);
  CHECK(meta->sensor.vfov_deg == 30);
  CHECK(meta->sensor.max_range_m == 50);  // default
  CHECK_FALSE(meta->T_WS.covariance);
  CHECK_FALSE(meta->truth);
}

TEST_CASE("a sidecar written and read back is unchanged") {
  ta::ScanMeta meta = ta::formats::parseSidecar(kGood).value();
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  cov(0, 1) = cov(1, 0) = 0.002;
  meta.T_WS.covariance = cov;
  meta.truth = ta::ScanTruth{ta::TerrainClass::kHill, {0.25, 0.7, 0.05}};
  const std::string text = ta::formats::writeSidecar(meta);
  const auto back = ta::formats::parseSidecar(text);
  REQUIRE(back.ok());
  CHECK(back->scan_id == meta.scan_id);
  CHECK(back->captured_at_ms == meta.captured_at_ms);
  CHECK(back->T_WS.translation_m == meta.T_WS.translation_m);
  CHECK(back->T_WS.rotation.coeffs() == meta.T_WS.rotation.coeffs());
  REQUIRE(back->T_WS.covariance);
  CHECK(*back->T_WS.covariance == cov);
  REQUIRE(back->truth);
  CHECK(back->truth->terrain_class == ta::TerrainClass::kHill);
  CHECK(back->truth->fraction[1] == 0.7);
  CHECK(ta::formats::writeSidecar(*back) == text);
}

// Found by fuzz_sidecar (fuzz/corpus/fuzz_sidecar/drifting_quaternion.json).
TEST_CASE(
    "a sidecar with a quaternion slightly off unit norm is written the same after one round") {
  const std::string text = replaced(kGood, "[0.9238795325112867, 0, 0, 0.3826834323650898]",
                                    "[0.9625365484550991, -0.02276423418005838, "
                                    "0.08083998899941375, 0.25781789125327276]");
  const auto meta = ta::formats::parseSidecar(text);
  REQUIRE(meta.ok());
  const std::string written = ta::formats::writeSidecar(*meta);
  const auto back = ta::formats::parseSidecar(written);
  REQUIRE(back.ok());
  CHECK(back->T_WS.rotation.coeffs() == meta->T_WS.rotation.coeffs());
  CHECK(ta::formats::writeSidecar(*back) == written);
}

TEST_CASE("bad sidecars are rejected with the offending field named") {
  struct Case {
    std::string text;
    std::string where;
  };
  const std::string g = kGood;
  const std::vector<Case> cases = {
      {"not json", "sidecar"},
      {"[1, 2]", "sidecar"},
      {replaced(g, "\"scan_id\": \"3f2b8c1e-0d4a-4e5b-9c6d-7e8f9a0b1c2d\",", ""), "scan_id"},
      {replaced(g, "3f2b8c1e-0d4a", "3f2b8c1e-0d4"), "scan_id"},
      {replaced(g, "\"rover-1\"", "\"rover 1\""), "rover_id"},
      {replaced(g, "\"rover-1\"", "7"), "rover_id"},
      {replaced(g, "2026-12-12T14:13:43.250Z", "last tuesday"), "captured_at"},
      {replaced(g, "[10.5, 4.25, 0.75]", "[10.5, 4.25]"), "pose.t"},
      {replaced(g, "[10.5, 4.25, 0.75]", "[10.5, \"x\", 0.75]"), "pose.t[1]"},
      {replaced(g, "0.9238795325112867", "1.5"), "pose.q"},
      {replaced(g, "\"q\": [0.9238795325112867, 0, 0, 0.3826834323650898]", "\"r\": 1"), "pose.q"},
      {replaced(g, "0.3826834323650898]}", "0.3826834323650898], \"covariance\": [1, 2]}"),
       "pose.covariance"},
      {replaced(g, "\"mast_height_m\": 0.6", "\"mast_height_m\": -1"), "sensor.mast_height_m"},
      {replaced(g, "\"hfov_deg\": 40", "\"hfov_deg\": 400"), "sensor.hfov_deg"},
      {replaced(g, "\"vfov_deg\": 30", "\"vfov_deg\": \"wide\""), "sensor.vfov_deg"},
      {std::string(100, '[') + std::string(100, ']'), "sidecar"},
  };
  for (const auto& c : cases) {
    INFO(c.text);
    const auto r = ta::formats::parseSidecar(c.text);
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().code == ta::ErrorCode::kInvalid);
    CHECK(r.error().where == c.where);
  }
}

TEST_CASE("JSON nesting is limited before any parser recursion") {
  CHECK(ta::formats::checkJsonNesting(R"({"a": [[["]]]]]]"]]]})", "body", 4).ok());
  CHECK_FALSE(ta::formats::checkJsonNesting("[[[[[]]]]]", "body", 4).ok());
  CHECK(ta::formats::checkJsonNesting("[[[[[]]]]]", "body", 5).ok());
}

TEST_CASE(
    "captured_at outside 1970-01-01..9999-12-31 is unprocessable, naming the field, and the last "
    "millisecond of 9999 comes back as it went in") {
  const std::string g = kGood;
  for (const char* when :
       {"9999-12-31T23:59:60Z", "9999-12-31T23:59:59.999-00:01", "1969-12-31T23:59:59.999Z",
        "0000-01-01T00:00:00Z", "1970-01-01T00:59:59+01:00"}) {
    INFO(when);
    const auto r = ta::formats::parseSidecar(replaced(g, "2026-12-12T14:13:43.250Z", when));
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().code == ta::ErrorCode::kUnprocessable);
    CHECK(r.error().where == "captured_at");
    CHECK_THAT(r.error().detail, Catch::Contains(when));
  }
  for (const auto& [when, ms] : {std::pair<const char*, std::int64_t>{
                                     "9999-12-31T23:59:59.999Z", ta::formats::kMaxCapturedAtMs},
                                 {"9999-12-31T23:59:60+00:01", std::int64_t{253402300740000}},
                                 {"1970-01-01T00:00:00Z", ta::formats::kMinCapturedAtMs}}) {
    INFO(when);
    const auto meta = ta::formats::parseSidecar(replaced(g, "2026-12-12T14:13:43.250Z", when));
    REQUIRE(meta.ok());
    CHECK(meta->captured_at_ms == ms);
    const auto back = ta::formats::parseSidecar(ta::formats::writeSidecar(*meta));
    REQUIRE(back.ok());
    CHECK(back->captured_at_ms == ms);
  }
}
