#include "ta/formats/report_json.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "ta/meshing/statistics_fields.hpp"

namespace ta::formats {
namespace {

// ordered_json keeps the keys in the order written, so a person reading a
// stats file sees the statistics as statistics_fields.hpp lists them.
using Json = nlohmann::ordered_json;

// JSON has no NaN or infinity; a value that is not finite (an error of a mesh
// with no triangles, say) is written as null rather than as invalid JSON.
Json number(double value) {
  return std::isfinite(value) ? Json(value) : Json(nullptr);
}

Json histogramJson(const meshing::SlopeHistogram& h) {
  Json fractions = Json::array();
  for (const double f : h.area_fraction) fractions.push_back(number(f));
  return Json{{"bin_deg", number(h.bin_deg)},
              {"counts", h.counts},
              {"area_fraction", std::move(fractions)}};
}

Json statisticsJson(const meshing::ScanStatistics& s) {
  Json j;
  for (const meshing::StatisticField& f : meshing::kStatisticFields) {
    j[std::string(f.name)] = number(s.*f.member);
  }
  j["slope_histogram"] = histogramJson(s.slope_histogram);
  j["slope_histogram_full"] = histogramJson(s.slope_histogram_full);
  return j;
}

// Direction (b) of the bound as proven, or null when the proof did not run
// (MeshingParams::prove_surface off leaves 0; every proof adds a rounding
// margin, so a proven bound is never 0).
bool surfaceProven(const meshing::DecimationReport& d) {
  return std::isfinite(d.surface_error_proven_m) && d.surface_error_proven_m > 0;
}

Json surfaceNumber(const meshing::DecimationReport& d, double value) {
  return surfaceProven(d) ? number(value) : Json(nullptr);
}

// DESIGN.md's "counts" row in one place, drawn from the stage reports. The
// bound both ways under the atlas's names: point_error_m, direction (a)
// (retained points to the final mesh), and surface_error_m, direction (b)
// (the final surface to the full-resolution one, proven; null if unknown).
Json countsJson(const meshing::MeshedScan& m) {
  const meshing::DecimationReport& d = m.report.decimation;
  return Json{
      {"input_points", m.report.triangulation.input_points},
      {"retained_points", m.full_resolution.vertexCount()},
      {"vertices_before", d.vertices_before},
      {"vertices_after", d.vertices_after},
      {"triangles_before", d.triangles_before},
      {"triangles_after", d.triangles_after},
      {"achieved_ratio", number(d.achieved_ratio)},
      {"measured_max_error_m", number(d.measured_max_error_m)},
      {"point_error_m", number(d.measured_max_error_m)},
      {"surface_error_m", surfaceNumber(d, d.surface_error_proven_m)},
      {"bound_m", number(d.bound_m)},
  };
}

Json triangulationJson(const meshing::TriangulationReport& t) {
  return Json{
      {"input_points", t.input_points},
      {"dropped_non_finite", t.dropped_non_finite},
      {"dropped_zero_range", t.dropped_zero_range},
      {"dropped_beyond_range", t.dropped_beyond_range},
      {"merged_duplicates", t.merged_duplicates},
      {"vertices", t.vertices},
      {"triangles", t.triangles},
      {"full_circle", t.full_circle},
  };
}

Json shadowJson(const meshing::ShadowReport& r) {
  return Json{
      {"triangles_before", r.triangles_before},
      {"removed_range_jump", r.removed_range_jump},
      {"removed_incidence", r.removed_incidence},
      {"removed_size", r.removed_size},
      {"triangles_after", r.triangles_after},
      {"vertices_dropped", r.vertices_dropped},
      {"angular_spacing_rad", number(r.angular_spacing_rad)},
  };
}

Json decimationJson(const meshing::DecimationReport& d) {
  return Json{
      {"vertices_before", d.vertices_before},
      {"vertices_after", d.vertices_after},
      {"triangles_before", d.triangles_before},
      {"triangles_after", d.triangles_after},
      {"achieved_ratio", number(d.achieved_ratio)},
      {"bound_m", number(d.bound_m)},
      {"measured_max_error_m", number(d.measured_max_error_m)},
      {"stopped_by_bound", d.stopped_by_bound},
      {"surface_error_proven_m", surfaceNumber(d, d.surface_error_proven_m)},
      {"surface_error_attained_m", surfaceNumber(d, d.surface_error_attained_m)},
      {"surface_triangles_unproven",
       surfaceProven(d) ? Json(d.surface_triangles_unproven) : Json(nullptr)},
      {"surface_proof_seconds", surfaceNumber(d, d.surface_proof_seconds)},
  };
}

}  // namespace

std::string meshingReportJson(const meshing::MeshedScan& meshed) {
  Json stages = Json::array();
  for (const meshing::StageTiming& t : meshed.report.stages) {
    stages.push_back(Json{{"stage", t.stage}, {"seconds", number(t.seconds)}});
  }
  const Json report{
      {"statistics", statisticsJson(meshed.statistics)},
      {"counts", countsJson(meshed)},
      {"triangulation", triangulationJson(meshed.report.triangulation)},
      {"shadow", shadowJson(meshed.report.shadow)},
      {"decimation", decimationJson(meshed.report.decimation)},
      {"stages", std::move(stages)},
      {"total_seconds", number(meshed.report.total_seconds)},
  };
  // Indented: the main reader is a person opening `atlas mesh --stats`.
  // Stage names come from our code, but replace rather than throw should one
  // ever carry invalid UTF-8.
  return report.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

}  // namespace ta::formats
