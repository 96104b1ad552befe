#include "ta/formats/sidecar.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "ta/core/bounds.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/json_limits.hpp"

namespace ta::formats {
namespace {

using nlohmann::json;

Result<double> number(const json& obj, const char* key, const std::string& where, bool required,
                      double fallback) {
  const auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) return Error::invalid(where + "." + key, "required");
    return fallback;
  }
  if (!it->is_number()) return Error::invalid(where + "." + key, "must be a number");
  const double v = it->get<double>();
  if (!std::isfinite(v)) return Error::invalid(where + "." + key, "must be finite");
  return v;
}

Result<std::vector<double>> numberArray(const json& v, std::size_t n, const std::string& where) {
  if (!v.is_array() || v.size() != n) {
    return Error::invalid(where, "must be an array of " + std::to_string(n) + " numbers");
  }
  std::vector<double> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!v[i].is_number()) {
      return Error::invalid(where + "[" + std::to_string(i) + "]", "must be a number");
    }
    out.push_back(v[i].get<double>());
    if (!std::isfinite(out.back())) {
      return Error::invalid(where + "[" + std::to_string(i) + "]", "must be finite");
    }
  }
  return out;
}

Result<std::string> string(const json& obj, const char* key, const std::string& where) {
  const auto it = obj.find(key);
  if (it == obj.end()) return Error::invalid(where + key, "required");
  if (!it->is_string()) return Error::invalid(where + key, "must be a string");
  return it->get<std::string>();
}

bool validRoverId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (const char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

Result<Pose> parsePose(const json& j) {
  if (!j.is_object()) return Error::invalid("pose", "must be an object with t and q");
  Pose pose;
  const auto t = j.find("t");
  if (t == j.end()) return Error::invalid("pose.t", "required");
  TA_ASSIGN_OR_RETURN(const auto tv, numberArray(*t, 3, "pose.t"));
  pose.translation_m = {tv[0], tv[1], tv[2]};
  const auto q = j.find("q");
  if (q == j.end()) return Error::invalid("pose.q", "required");
  TA_ASSIGN_OR_RETURN(const auto qv, numberArray(*q, 4, "pose.q"));
  pose.rotation = Eigen::Quaterniond(qv[0], qv[1], qv[2], qv[3]);
  if (const auto c = j.find("covariance"); c != j.end() && !c->is_null()) {
    TA_ASSIGN_OR_RETURN(const auto cv, numberArray(*c, 36, "pose.covariance"));
    Eigen::Matrix<double, 6, 6> m;
    for (int r = 0; r < 6; ++r)
      for (int col = 0; col < 6; ++col) m(r, col) = cv[static_cast<std::size_t>(r * 6 + col)];
    pose.covariance = m;
  }
  // Bounds (ta/core/bounds.hpp): t within the site, |q| within 1e-3 of 1
  // (renormalised here), a finite symmetric covariance.
  return normalizedPose(pose, "pose");
}

Result<SensorInfo> parseSensor(const json& j) {
  SensorInfo s;
  if (j.is_null()) return s;
  if (!j.is_object()) return Error::invalid("sensor", "must be an object");
  if (const auto m = j.find("model"); m != j.end()) {
    if (!m->is_string()) return Error::invalid("sensor.model", "must be a string");
    s.model = m->get<std::string>();
  }
  TA_ASSIGN_OR_RETURN(s.mast_height_m,
                      number(j, "mast_height_m", "sensor", false, s.mast_height_m));
  TA_ASSIGN_OR_RETURN(s.hfov_deg, number(j, "hfov_deg", "sensor", false, s.hfov_deg));
  TA_ASSIGN_OR_RETURN(s.vfov_deg, number(j, "vfov_deg", "sensor", false, s.vfov_deg));
  TA_ASSIGN_OR_RETURN(s.max_range_m, number(j, "max_range_m", "sensor", false, s.max_range_m));
  TA_RETURN_IF_ERROR(validateSensorInfo(s, "sensor"));
  return s;
}

Result<ScanTruth> parseTruth(const json& j) {
  if (!j.is_object()) return Error::invalid("truth", "must be an object");
  ScanTruth truth;
  TA_ASSIGN_OR_RETURN(const auto name, string(j, "class", "truth."));
  TA_ASSIGN_OR_RETURN(truth.terrain_class, parseTerrainClass(name, "truth.class"));
  if (const auto f = j.find("fraction"); f != j.end()) {
    if (!f->is_object()) return Error::invalid("truth.fraction", "must be an object");
    for (int c = 0; c < kTerrainClassCount; ++c) {
      const char* cname = terrainClassName(static_cast<TerrainClass>(c));
      TA_ASSIGN_OR_RETURN(truth.fraction[c], number(*f, cname, "truth.fraction", false, 0.0));
      if (truth.fraction[c] < 0 || truth.fraction[c] > 1) {
        return Error::invalid(std::string("truth.fraction.") + cname, "must be within [0, 1]");
      }
    }
  }
  return truth;
}

}  // namespace

Result<ScanMeta> parseSidecar(std::string_view text) {
  TA_RETURN_IF_ERROR(checkJsonNesting(text, "sidecar"));
  const json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Error::invalid("sidecar", "not valid JSON");
  if (!j.is_object()) return Error::invalid("sidecar", "must be a JSON object");
  ScanMeta meta;
  TA_ASSIGN_OR_RETURN(const auto id, string(j, "scan_id", ""));
  TA_ASSIGN_OR_RETURN(meta.scan_id, ScanId::parse(id, "scan_id"));
  TA_ASSIGN_OR_RETURN(meta.rover_id, string(j, "rover_id", ""));
  if (!validRoverId(meta.rover_id)) {
    return Error::invalid("rover_id", "must be 1-64 characters of A-Z a-z 0-9 . _ -");
  }
  TA_ASSIGN_OR_RETURN(const auto when, string(j, "captured_at", ""));
  TA_ASSIGN_OR_RETURN(meta.captured_at_ms, parseRfc3339(when, "captured_at"));
  // Outside this range a time does not come back as it went in (a year
  // 10000 has five digits, e.g. 9999-12-31T23:59:60Z folded onto the next
  // second), so it is refused here rather than fail after it was accepted.
  if (meta.captured_at_ms < kMinCapturedAtMs || meta.captured_at_ms > kMaxCapturedAtMs) {
    return Error::unprocessable("captured_at",
                                "'" + std::string(when.substr(0, 40)) +
                                    "' is outside 1970-01-01T00:00:00Z..9999-12-31T23:59:59.999Z, "
                                    "the capture times the atlas stores");
  }
  const auto pose = j.find("pose");
  if (pose == j.end()) return Error::invalid("pose", "required");
  TA_ASSIGN_OR_RETURN(meta.T_WS, parsePose(*pose));
  const auto sensor = j.find("sensor");
  TA_ASSIGN_OR_RETURN(meta.sensor, parseSensor(sensor == j.end() ? json() : *sensor));
  if (const auto truth = j.find("truth"); truth != j.end() && !truth->is_null()) {
    TA_ASSIGN_OR_RETURN(meta.truth, parseTruth(*truth));
  }
  return meta;
}

std::string writeSidecar(const ScanMeta& meta) {
  // ordered_json keeps the documented key order so files diff cleanly.
  nlohmann::ordered_json j;
  j["scan_id"] = meta.scan_id.str();
  j["rover_id"] = meta.rover_id;
  j["captured_at"] = formatRfc3339(meta.captured_at_ms);
  const auto& p = meta.T_WS;
  j["pose"]["t"] = {p.translation_m.x(), p.translation_m.y(), p.translation_m.z()};
  j["pose"]["q"] = {p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()};
  if (p.covariance) {
    auto& c = j["pose"]["covariance"] = nlohmann::ordered_json::array();
    for (int r = 0; r < 6; ++r)
      for (int col = 0; col < 6; ++col) c.push_back((*p.covariance)(r, col));
  }
  j["sensor"]["model"] = meta.sensor.model;
  j["sensor"]["mast_height_m"] = meta.sensor.mast_height_m;
  j["sensor"]["hfov_deg"] = meta.sensor.hfov_deg;
  j["sensor"]["vfov_deg"] = meta.sensor.vfov_deg;
  j["sensor"]["max_range_m"] = meta.sensor.max_range_m;
  if (meta.truth) {
    j["truth"]["class"] = terrainClassName(meta.truth->terrain_class);
    for (int c = 0; c < kTerrainClassCount; ++c) {
      j["truth"]["fraction"][terrainClassName(static_cast<TerrainClass>(c))] =
          meta.truth->fraction[c];
    }
  }
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace ta::formats
