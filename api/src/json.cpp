#include "json.hpp"

#include <cstdio>

#include "ta/meshing/time.hpp"

namespace ta::api {
namespace {

Json vec3(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

void putTime(Json& j, const std::string& name, std::int64_t ms) {
  j[name] = formatRfc3339(ms);
  j[name + "_ms"] = ms;
}

Json histogramJson(const SlopeHistogram& h) {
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
    probability[terrainClassName(static_cast<TerrainClass>(k))] = c->probability[static_cast<std::size_t>(k)];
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

Json statisticsJson(const ScanStatistics& s) {
  return {{"effective_range_m", s.effective_range_m},
          {"total_area_m2", s.total_area_m2},
          {"projected_area_m2", s.projected_area_m2},
          {"coverage_pct", s.coverage_pct},
          {"coverage_max_range_pct", s.coverage_max_range_pct},
          {"perimeter_m", s.perimeter_m},
          {"max_elevation_m", s.max_elevation_m},
          {"relief_m", s.relief_m},
          {"mean_slope_deg", s.mean_slope_deg},
          {"slope_std_deg", s.slope_std_deg},
          {"mean_slope_area_deg", s.mean_slope_area_deg},
          {"slope_std_area_deg", s.slope_std_area_deg},
          {"slope_histogram", histogramJson(s.slope_histogram)},
          {"slope_histogram_full", histogramJson(s.slope_histogram_full)}};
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
  j["counts"] = {{"input_points", s.counts.input_points},
                 {"retained_points", s.counts.retained_points},
                 {"vertices_full", s.counts.vertices_full},
                 {"triangles_full", s.counts.triangles_full},
                 {"vertices", s.counts.vertices},
                 {"triangles", s.counts.triangles}};
  j["decimation"] = {{"target_ratio", s.target_ratio},
                     {"max_error_m", s.max_error_m},
                     {"achieved_ratio", s.achieved_ratio},
                     {"measured_error_m", s.measured_error_m}};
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
  Json classes = Json::object();
  for (int k = 0; k < kTerrainClassCount; ++k) {
    classes[terrainClassName(static_cast<TerrainClass>(k))] = s.class_counts[static_cast<std::size_t>(k)];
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

}  // namespace ta::api
