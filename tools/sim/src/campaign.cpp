#include "ta/sim/campaign.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numbers>
#include <system_error>

#include "ta/core/time.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/sim/random.hpp"

namespace ta::sim {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr std::uint64_t kPoseStream = 0x504F5345ULL;
// Previews (1k rays each) of valid draws per scan, and the cap on draws: the
// validity rules are cheap (microseconds), and in the rock field only ~1 % of
// draws pass them, so invalid draws must not use up the preview budget.
constexpr int kPoseAttempts = 60;
constexpr int kMaxPoseDraws = 20000;
constexpr std::size_t kPreviewRays = 1024;
// A draw that sees at least this share of its intended zone is taken at once.
constexpr double kGoodEnoughFraction = 0.6;
constexpr double kMaxSlopeDeg = 15.0;
constexpr double kMaxResidualM = 0.08;

// Where the hill's gentle slope faces: rovers intending "hill" look at it.
constexpr double kHillAimXM = 31.0;
constexpr double kHillAimYM = 15.0;

bool validRoverId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
           c == '_' || c == '-';
  });
}

RoverPose2d samplePose(Rng& rng, TerrainClass intended, double margin) {
  RoverPose2d p;
  const double y_lo = margin, y_hi = kSiteSizeYM - margin;
  switch (intended) {
    case TerrainClass::kFlat:
      p.x_m = rng.uniform(margin, 17.0);
      p.y_m = rng.uniform(y_lo, y_hi);
      p.yaw_deg = rng.uniform(0.0, 360.0);
      break;
    case TerrainClass::kHill:
      if (rng.uniform() < 0.7) {
        // At the foot or on the gentle west slope, looking up it.
        p.x_m = rng.uniform(16.0, 27.0);
        p.y_m = rng.uniform(8.0, 22.0);
        p.yaw_deg = std::atan2(kHillAimYM - p.y_m, kHillAimXM - p.x_m) * kRadToDeg +
                    rng.uniform(-35.0, 35.0);
      } else {
        // On the upper slope, looking across the hill.
        p.x_m = rng.uniform(25.0, 32.0);
        p.y_m = rng.uniform(9.0, 21.0);
        p.yaw_deg = rng.uniform(0.0, 360.0);
      }
      break;
    case TerrainClass::kObstacles:
      p.x_m = rng.uniform(kRockFieldStartXM + 1.0, kSiteSizeXM - margin);
      p.y_m = rng.uniform(y_lo, y_hi);
      p.yaw_deg = rng.uniform(0.0, 360.0);
      break;
  }
  p.yaw_deg = std::fmod(p.yaw_deg + 360.0, 360.0);
  return p;
}

std::string indexedName(std::size_t index, const char* ext) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "scan_%03zu.%s", index, ext);
  return buf;
}

nlohmann::ordered_json fractionsJson(const ScanTruth& t) {
  nlohmann::ordered_json j;
  for (int k = 0; k < kTerrainClassCount; ++k)
    j[terrainClassName(static_cast<TerrainClass>(k))] = t.fraction[k];
  return j;
}

std::string manifestJson(const Site& site, const CampaignParams& params,
                         const CampaignReport& report) {
  const SiteParams& s = site.params();
  const LidarParams& l = params.lidar;
  nlohmann::ordered_json m;
  m["generator"] = "atlas simulate";
  m["seed"] = s.seed;
  m["site"] = {{"size_x_m", kSiteSizeXM},
               {"size_y_m", kSiteSizeYM},
               {"cell_m", site.cellM()},
               {"roughness_m", s.roughness_m},
               {"undulation_m", s.undulation_m},
               {"hill_height_m", s.hill_height_m},
               {"cliff_width_m", s.cliff_width_m},
               {"flat_rock_k", s.flat_rock_k},
               {"field_rock_k", s.field_rock_k},
               {"rock_min_diameter_m", s.rock_min_diameter_m},
               {"rock_max_diameter_m", s.rock_max_diameter_m},
               {"rock_count", site.rocks().size()},
               {"pipe_outer_radius_m", s.pipe_outer_radius_m},
               {"pipe_wall_m", s.pipe_wall_m},
               {"pipe_length_m", s.pipe_length_m},
               {"pipe_sink_m", s.pipe_sink_m}};
  // Thread count is left out on purpose: it never changes the output.
  m["lidar"] = {{"model", l.model},
                {"target_points", l.target_points},
                {"pan", l.pan},
                {"hfov_deg", l.pan ? 360.0 : l.hfov_deg},
                {"vfov_deg", l.vfov_deg},
                {"sensor_pitch_deg", l.sensor_pitch_deg},
                {"mast_height_m", l.mast_height_m},
                {"max_range_m", l.max_range_m},
                {"noise_sigma_m", l.noise_sigma_m}};
  m["campaign"] = {{"scan_count", report.scans.size()},
                   {"rover_id", params.rover_id},
                   {"base_time", formatRfc3339(params.base_time_ms)},
                   {"time_step_ms", params.time_step_ms},
                   {"edge_margin_m", params.edge_margin_m},
                   {"poses", params.poses.empty() ? "sampled" : "given"}};
  std::size_t per_class[kTerrainClassCount] = {0, 0, 0};
  nlohmann::ordered_json scans = nlohmann::ordered_json::array();
  for (const CampaignScanRecord& r : report.scans) {
    const ScanTruth truth = r.meta.truth.value_or(ScanTruth{});
    ++per_class[static_cast<int>(truth.terrain_class)];
    nlohmann::ordered_json j;
    j["index"] = r.index;
    j["ply"] = r.ply_file;
    j["sidecar"] = r.sidecar_file;
    j["scan_id"] = r.meta.scan_id.str();
    j["captured_at"] = formatRfc3339(r.meta.captured_at_ms);
    j["intended_class"] = terrainClassName(r.intended);
    j["class"] = terrainClassName(truth.terrain_class);
    j["fraction"] = fractionsJson(truth);
    j["point_count"] = r.point_count;
    j["rover_pose"] = {{"x_m", r.pose.x_m}, {"y_m", r.pose.y_m}, {"yaw_deg", r.pose.yaw_deg}};
    scans.push_back(std::move(j));
  }
  nlohmann::ordered_json counts;
  for (int k = 0; k < kTerrainClassCount; ++k)
    counts[terrainClassName(static_cast<TerrainClass>(k))] = per_class[k];
  m["class_counts"] = counts;
  m["scans"] = std::move(scans);
  return m.dump(2) + "\n";
}

}  // namespace

Status validateCampaignParams(const CampaignParams& p) {
  if (p.poses.empty() && p.scan_count > 10000) {
    return Error::invalid("campaign.scan_count", "must be within [0, 10000]");
  }
  if (p.poses.size() > 10000) return Error::invalid("campaign.poses", "at most 10000 poses");
  if (!validRoverId(p.rover_id)) {
    return Error::invalid("campaign.rover_id", "must be 1 to 64 characters of [A-Za-z0-9._-]");
  }
  if (p.time_step_ms < 0) return Error::invalid("campaign.time_step_ms", "must not be negative");
  if (!std::isfinite(p.edge_margin_m) || p.edge_margin_m < 0.6 || p.edge_margin_m > 8.0) {
    return Error::invalid("campaign.edge_margin_m",
                          "must be within [0.6, 8] m (the rover is 1 m long)");
  }
  return validateLidarParams(p.lidar);
}

Status checkCampaignPose(const Site& site, const RoverPlacement& placement, double margin_m) {
  const RoverPose2d& p = placement.pose;
  if (!site.contains(p.x_m, p.y_m, margin_m))
    return Error::invalid("pose", "too close to the site edge");
  if (placement.slope_deg > kMaxSlopeDeg) return Error::invalid("pose", "ground too steep");
  if (placement.max_residual_m > kMaxResidualM)
    return Error::invalid("pose", "ground too uneven under the rover");
  if (site.pipe().inFootprint(p.x_m, p.y_m, 1.0 + 0.5 * kRoverLengthM)) {
    return Error::invalid("pose", "on or next to the pipe");
  }
  for (const Crater& c : site.craters()) {
    if (std::hypot(p.x_m - c.x_m, p.y_m - c.y_m) < c.radius_m + 0.8)
      return Error::invalid("pose", "in a crater");
  }
  // Rock tops under the footprint, 10 cm apart, with 10 cm clearance.
  const double yaw = p.yaw_deg * std::numbers::pi / 180.0;
  const double cx = std::cos(yaw), sx = std::sin(yaw);
  for (double a = -0.5 * kRoverLengthM - 0.1; a <= 0.5 * kRoverLengthM + 0.1 + 1e-9; a += 0.1) {
    for (double c = -0.5 * kRoverWidthM - 0.1; c <= 0.5 * kRoverWidthM + 0.1 + 1e-9; c += 0.1) {
      if (site.isRockAt(p.x_m + a * cx - c * sx, p.y_m + a * sx + c * cx)) {
        return Error::invalid("pose", "on a rock");
      }
    }
  }
  return {};
}

Result<RoverPose2d> chooseCampaignPose(const Site& site, const CampaignParams& params,
                                       std::size_t index, TerrainClass intended) {
  Rng rng(hashMix(site.params().seed, kPoseStream, index));
  LidarParams preview_lidar = params.lidar;
  preview_lidar.threads = 1;  // 1k rays: threads would cost more than they save
  bool found = false;
  RoverPose2d best;
  double best_score = -1.0;
  int previews = 0;
  for (int draw = 0; draw < kMaxPoseDraws && previews < kPoseAttempts; ++draw) {
    const RoverPose2d pose = samplePose(rng, intended, params.edge_margin_m);
    auto placed = placeRover(site, pose, preview_lidar);
    if (!placed.ok()) continue;
    if (!checkCampaignPose(site, *placed, params.edge_margin_m).ok()) continue;
    ++previews;
    const ScanPreview preview = previewScan(site, *placed, preview_lidar, kPreviewRays);
    if (preview.hit_fraction < 0.05) continue;
    const double score = preview.truth.fraction[static_cast<int>(intended)];
    if (score > best_score) {
      best_score = score;
      best = pose;
      found = true;
    }
    if (preview.truth.terrain_class == intended && score >= kGoodEnoughFraction) break;
  }
  if (!found) {
    return Error::internal("campaign", "no valid pose found for scan " + std::to_string(index) +
                                           " (intended " + terrainClassName(intended) + ") in " +
                                           std::to_string(kMaxPoseDraws) + " draws");
  }
  return best;
}

Result<CampaignScan> simulateCampaignScan(const Site& site, const CampaignParams& params,
                                          std::size_t index) {
  CampaignScan out;
  out.intended = static_cast<TerrainClass>(index % kTerrainClassCount);
  if (params.poses.empty()) {
    TA_ASSIGN_OR_RETURN(out.pose, chooseCampaignPose(site, params, index, out.intended));
  } else {
    out.pose = params.poses[index];
  }
  ScanRequest request;
  request.rover = out.pose;
  request.scan_index = index;
  request.rover_id = params.rover_id;
  request.captured_at_ms =
      params.base_time_ms + static_cast<std::int64_t>(index) * params.time_step_ms;
  auto sim = simulateScan(site, request, params.lidar);
  if (!sim.ok()) {
    Error e = std::move(sim).takeError();
    e.where = "scan " + std::to_string(index) + ": " + e.where;
    return e;
  }
  out.sim = std::move(*sim);
  if (!params.poses.empty()) {
    out.intended = out.sim.scan.meta.truth->terrain_class;
    // A given pose is no campaign's scan i: its id comes from what it is.
    out.sim.scan.meta.scan_id = contentScanId(site.params().seed, out.sim.scan);
  }
  return out;
}

Result<CampaignReport> runCampaign(const Site& site, const CampaignParams& params,
                                   const std::filesystem::path& out_dir,
                                   const CampaignProgress& progress) {
  TA_RETURN_IF_ERROR(validateCampaignParams(params));
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return Error::io(out_dir.string(), "cannot create directory: " + ec.message());

  const std::size_t total = params.poses.empty() ? params.scan_count : params.poses.size();
  CampaignReport report;
  report.scans.reserve(total);
  for (std::size_t i = 0; i < total; ++i) {
    CampaignScanRecord rec;
    rec.index = i;
    TA_ASSIGN_OR_RETURN(CampaignScan scan, simulateCampaignScan(site, params, i));
    rec.pose = scan.pose;
    rec.intended = scan.intended;
    SimulatedScan* const sim = &scan.sim;
    rec.ply_file = indexedName(i, "ply");
    rec.sidecar_file = indexedName(i, "json");
    rec.point_count = sim->scan.cloud.size();
    TA_RETURN_IF_ERROR(formats::writeFileBytes(
        out_dir / rec.ply_file,
        formats::writePly(sim->scan.cloud, formats::PlyEncoding::kBinaryLittleEndian)));
    TA_RETURN_IF_ERROR(
        formats::writeFileBytes(out_dir / rec.sidecar_file, formats::writeSidecar(sim->scan.meta)));
    rec.meta = std::move(sim->scan.meta);
    report.scans.push_back(std::move(rec));
    if (progress) progress(report.scans.back(), total);
  }
  TA_RETURN_IF_ERROR(
      formats::writeFileBytes(out_dir / report.manifest_file, manifestJson(site, params, report)));
  return report;
}

}  // namespace ta::sim
