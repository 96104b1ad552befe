#include "json.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

#include "query.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/json_limits.hpp"
#include "ta/meshing/statistics_fields.hpp"

namespace ta::api {
namespace {

Json vec3(const Eigen::Vector3d& v) {
  return Json::array({v.x(), v.y(), v.z()});
}

void putTime(Json& j, const std::string& name, std::int64_t ms) {
  j[name] = formatRfc3339(ms);
  j[name + "_ms"] = ms;
}

Json histogramJson(const meshing::SlopeHistogram& h) {
  return {{"bin_deg", h.bin_deg}, {"counts", h.counts}, {"area_fraction", h.area_fraction}};
}

Json sensorJson(const SensorInfo& s) {
  return {{"model", s.model},
          {"mast_height_m", s.mast_height_m},
          {"hfov_deg", s.hfov_deg},
          {"vfov_deg", s.vfov_deg},
          {"max_range_m", s.max_range_m}};
}

Json classJson(const std::optional<storage::SubmapClass>& c) {
  if (!c) return nullptr;
  Json probability = Json::object();
  for (int k = 0; k < kTerrainClassCount; ++k) {
    probability[terrainClassName(static_cast<TerrainClass>(k))] =
        c->probability[static_cast<std::size_t>(k)];
  }
  return {{"name", terrainClassName(c->terrain_class)},
          {"probability", std::move(probability)},
          {"model_version", c->model_version}};
}

std::string hex(const storage::Sha256Digest& d) {
  std::string out;
  out.reserve(64);
  char buf[3];
  for (const auto b : d) {
    std::snprintf(buf, sizeof buf, "%02x", b);
    out += buf;
  }
  return out;
}

// Follows nlohmann-json's parse events to know which field it is reading,
// so a parse error (a number past double, a bad literal) can name it.
class FieldTracker {
 public:
  bool operator()(int /*depth*/, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        levels_.push_back({false, 0, {}});
        break;
      case Json::parse_event_t::array_start:
        levels_.push_back({true, 0, {}});
        break;
      case Json::parse_event_t::key:
        if (!levels_.empty() && parsed.is_string())
          levels_.back().key = parsed.get<std::string>().substr(0, 60);
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!levels_.empty()) levels_.pop_back();
        elementDone();
        break;
      case Json::parse_event_t::value:
        elementDone();
        break;
    }
    return true;
  }

  // The field being read: "t[2]", "T_from_to.q", or "" at the top.
  std::string path() const {
    std::string out;
    for (const auto& level : levels_) {
      if (level.array) {
        out += "[" + std::to_string(level.index) + "]";
      } else if (!level.key.empty()) {
        out = fieldPath(out, level.key);
      } else {
        break;
      }
    }
    return out;
  }

 private:
  struct Level {
    bool array = false;
    std::size_t index = 0;  // the element being read, in an array
    std::string key;        // the member being read, in an object (empty between members)
  };

  void elementDone() {
    if (levels_.empty()) return;
    if (levels_.back().array) {
      ++levels_.back().index;
    } else {
      levels_.back().key.clear();
    }
  }

  std::vector<Level> levels_;
};

Result<std::vector<double>> finiteNumbers(const Json& j, std::size_t n, const std::string& where) {
  if (!j.is_array() || j.size() != n) {
    return Error::invalid(where,
                          "must be an array of " + std::to_string(n) + " numbers" +
                              (j.is_array() ? ", got " + std::to_string(j.size()) : std::string()));
  }
  std::vector<double> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string at = where + "[" + std::to_string(i) + "]";
    if (!j[i].is_number()) return Error::invalid(at, "must be a number");
    out.push_back(j[i].get<double>());
    if (!std::isfinite(out.back())) return Error::invalid(at, "must be finite");
  }
  return out;
}

}  // namespace

Response jsonResponse(int status, const Json& body) {
  Response r;
  r.status = status;
  r.body = body.dump(-1, ' ', false, Json::error_handler_t::replace);
  return r;
}

Json poseJson(const Pose& p) {
  Json j = {{"t", vec3(p.translation_m)},
            {"q", Json::array({p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()})}};
  if (p.covariance) {
    Json c = Json::array();
    for (int r = 0; r < 6; ++r) {
      for (int col = 0; col < 6; ++col) c.push_back((*p.covariance)(r, col));
    }
    j["covariance"] = std::move(c);
  }
  return j;
}

Json boxJson(const storage::Box3& b) {
  if (b.empty()) return nullptr;
  return {{"min", vec3(b.min_m)}, {"max", vec3(b.max_m)}};
}

Json statisticsJson(const meshing::ScanStatistics& s) {
  Json j;
  for (const meshing::StatisticField& f : meshing::kStatisticFields) {
    j[std::string(f.name)] = s.*f.member;
  }
  j["slope_histogram"] = histogramJson(s.slope_histogram);
  j["slope_histogram_full"] = histogramJson(s.slope_histogram_full);
  return j;
}

Json levelJson(const storage::SubmapLevel& l) {
  Json j;
  j["max_error_m"] = l.max_error_m;
  j["point_error_m"] = l.point_error_m;
  j["surface_error_m"] = l.surface_error_m ? Json(*l.surface_error_m) : Json(nullptr);
  j["measured_error_m"] = l.measuredErrorM();
  j["vertices"] = l.vertices;
  j["triangles"] = l.triangles;
  j["mesh_bytes"] = l.mesh_bytes;
  j["position_bits"] = l.position_bits;
  j["quantization_error_m"] = l.quantization_error_m;
  j["coarse"] = l.coarse;
  return j;
}

Result<Json> submapWithLevelsJson(storage::Atlas& atlas, const storage::SubmapRecord& submap) {
  TA_ASSIGN_OR_RETURN(const auto levels, atlas.submapLevels(submap.id));
  Json j = submapJson(submap);
  Json list = Json::array();
  for (const auto& level : levels) list.push_back(levelJson(level));
  j["levels"] = std::move(list);
  return j;
}

namespace {
// The shortest decimal that reads back as v.
std::string shortestText(double v) {
  char buf[40];
  for (int digits = 6; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}
}  // namespace

void addLevelHeaders(Response& r, double level_max_error_m, double level_error_m) {
  r.headers.emplace_back("X-Level-Max-Error-M", shortestText(level_max_error_m));
  r.headers.emplace_back("X-Level-Error-M", shortestText(level_error_m));
}

Json submapJson(const storage::SubmapRecord& s) {
  Json j;
  j["id"] = s.id.value;
  j["scan_id"] = s.scan_id.str();
  j["rover_id"] = s.rover_id;
  putTime(j, "captured_at", s.captured_at_ms);
  j["pose"] = poseJson(s.T_WS);
  j["sensor"] = sensorJson(s.sensor);
  j["box"] = boxJson(s.box_w);
  j["counts"] = {
      {"input_points", s.counts.input_points},   {"retained_points", s.counts.retained_points},
      {"vertices_full", s.counts.vertices_full}, {"triangles_full", s.counts.triangles_full},
      {"vertices", s.counts.vertices},           {"triangles", s.counts.triangles}};
  j["decimation"] = {
      {"target_ratio", s.target_ratio},
      {"max_error_m", s.max_error_m},
      {"achieved_ratio", s.achieved_ratio},
      {"measured_error_m", s.measured_error_m},
      {"point_error_m", s.point_error_m},
      {"surface_error_m", s.surface_error_m ? Json(*s.surface_error_m) : Json(nullptr)}};
  j["mesh"] = {{"mesh_bytes", s.mesh_bytes},
               {"position_bits", s.position_bits},
               {"quantization_error_m", s.quantization_error_m}};
  j["statistics"] = statisticsJson(s.statistics);
  j["class"] = classJson(s.classification);
  j["version"] = s.version;
  putTime(j, "created_at", s.created_at_ms);
  putTime(j, "updated_at", s.updated_at_ms);
  j["software"] = s.software;
  return j;
}

Json scanJson(const storage::ScanRecord& s) {
  Json j;
  j["scan_id"] = s.scan_id.str();
  j["rover_id"] = s.rover_id;
  j["status"] = storage::scanStatusName(s.status);
  j["error"] = s.error.empty() ? Json(nullptr) : Json(s.error);
  j["attempts"] = s.attempts;
  putTime(j, "captured_at", s.captured_at_ms);
  putTime(j, "received_at", s.received_at_ms);
  putTime(j, "updated_at", s.updated_at_ms);
  j["point_count"] = s.point_count;
  j["points_kept"] = s.points_kept;
  j["payload_sha256"] = hex(s.payload_sha256);
  j["submap_id"] = s.submap ? Json(s.submap->value) : Json(nullptr);
  return j;
}

Json graphEdgeJson(const storage::GraphEdge& e) {
  Json j;
  j["id"] = e.id;
  j["from"] = e.from.value;
  j["to"] = e.to.value;
  j["T_from_to"] = poseJson(e.T_from_to);
  j["source"] = e.source;
  putTime(j, "created_at", e.created_at_ms);
  return j;
}

Json demInfoJson(const storage::DemInfo& d) {
  Json j;
  j["x0_m"] = d.x0_m;
  j["y0_m"] = d.y0_m;
  j["cell_m"] = d.cell_m;
  j["ncols"] = d.ncols;
  j["nrows"] = d.nrows;
  j["source"] = d.source;
  putTime(j, "imported_at", d.imported_at_ms);
  return j;
}

Json summaryJson(const storage::AtlasSummary& s) {
  Json j;
  j["submaps"] = s.submaps;
  j["scans_queued"] = s.scans_queued;
  j["scans_processing"] = s.scans_processing;
  j["scans_done"] = s.scans_done;
  j["scans_failed"] = s.scans_failed;
  j["extent"] = boxJson(s.extent_w);
  if (s.updated_at_ms) {
    putTime(j, "updated_at", *s.updated_at_ms);
  } else {
    j["updated_at"] = nullptr;
    j["updated_at_ms"] = nullptr;
  }
  Json classes = Json::object();
  for (int k = 0; k < kTerrainClassCount; ++k) {
    classes[terrainClassName(static_cast<TerrainClass>(k))] =
        s.class_counts[static_cast<std::size_t>(k)];
  }
  j["class_counts"] = std::move(classes);
  j["unclassified"] = s.unclassified;
  j["dem"] = s.dem ? demInfoJson(*s.dem) : Json(nullptr);
  return j;
}

Json elevationJson(double x_m, double y_m, const storage::Elevation& e) {
  const bool known = e.source != storage::ElevationSource::kUnknown;
  Json j;
  j["x"] = x_m;
  j["y"] = y_m;
  j["z_m"] = known ? Json(e.z_m) : Json(nullptr);
  j["source"] = storage::elevationSourceName(e.source);
  j["submap_id"] = e.submap ? Json(e.submap->value) : Json(nullptr);
  return j;
}

std::string etagOf(const storage::SubmapRecord& s) {
  return "\"" + std::to_string(s.id.value) + "-" + std::to_string(s.version) + "\"";
}

std::string mediaTypeOf(std::string_view content_type) {
  const auto semi = content_type.find(';');
  std::string_view t = content_type.substr(0, semi);
  while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) t.remove_prefix(1);
  while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.remove_suffix(1);
  return asciiLower(t);
}

std::string fieldPath(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

Result<Json> parseJsonBody(const Request& request, std::size_t max_bytes) {
  const std::string type = mediaTypeOf(request.header("content-type"));
  if (type != "application/json") {
    return Error::unsupported(
        "content-type", "expected application/json, got " +
                            (type.empty() ? std::string("none") : "'" + type.substr(0, 60) + "'"));
  }
  if (request.body.size() > max_bytes) {
    return Error::tooLarge("body", "larger than " + std::to_string(max_bytes) + " bytes");
  }
  // nlohmann-json stops at a NUL as if the text ended there, so a body with
  // one (and whatever follows it) would pass; JSON text never holds a raw NUL.
  if (const auto nul = request.body.find('\0'); nul != std::string::npos) {
    return Error::invalid("body", "not valid JSON: a NUL byte at offset " + std::to_string(nul));
  }
  TA_RETURN_IF_ERROR(formats::checkJsonNesting(request.body, "body"));
  FieldTracker tracker;
  try {
    return Json::parse(request.body, std::ref(tracker));
  } catch (const Json::exception& e) {
    // parse_error, or out_of_range for a number past double (1e400).
    const std::string field = tracker.path();
    return Error::invalid(field.empty() ? "body" : field,
                          std::string("not valid JSON: ") + e.what());
  }
}

Status allowOnlyKeys(const Json& object, std::initializer_list<std::string_view> keys,
                     const std::string& parent) {
  for (const auto& item : object.items()) {
    bool known = false;
    for (const auto k : keys) known = known || k == item.key();
    if (!known) {
      std::string list;
      for (const auto k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
      return Error::invalid(fieldPath(parent, item.key().substr(0, 60)),
                            "unknown field (expected " + list + ")");
    }
  }
  return {};
}

Result<Pose> poseFromJson(const Json& j, const std::string& where, PoseKind kind) {
  if (!j.is_object()) {
    return Error::invalid(where.empty() ? "body" : where, "must be an object {t, q, covariance?}");
  }
  TA_RETURN_IF_ERROR(allowOnlyKeys(j, {"t", "q", "covariance"}, where));
  Pose pose;
  const auto t = j.find("t");
  if (t == j.end()) return Error::invalid(fieldPath(where, "t"), "required: [x, y, z] in metres");
  TA_ASSIGN_OR_RETURN(const auto tv, finiteNumbers(*t, 3, fieldPath(where, "t")));
  pose.translation_m = {tv[0], tv[1], tv[2]};
  const auto q = j.find("q");
  if (q == j.end())
    return Error::invalid(fieldPath(where, "q"), "required: [w, x, y, z], a unit quaternion");
  TA_ASSIGN_OR_RETURN(const auto qv, finiteNumbers(*q, 4, fieldPath(where, "q")));
  pose.rotation = Eigen::Quaterniond(qv[0], qv[1], qv[2], qv[3]);
  if (const auto c = j.find("covariance"); c != j.end() && !c->is_null()) {
    TA_ASSIGN_OR_RETURN(const auto cv, finiteNumbers(*c, 36, fieldPath(where, "covariance")));
    Eigen::Matrix<double, 6, 6> m;
    for (int r = 0; r < 6; ++r) {
      for (int col = 0; col < 6; ++col) m(r, col) = cv[static_cast<std::size_t>(r * 6 + col)];
    }
    pose.covariance = m;
  }
  // The bounds of ta/core/bounds.hpp; q is renormalised for storage.
  return normalizedPose(pose, where, kind);
}

}  // namespace ta::api
