#include "ta/sim/lidar.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <thread>

#include "ta/sim/random.hpp"

namespace ta::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
// Truth raster: hits are counted on cells of this size (see simulateScan).
constexpr double kTruthCellM = 0.25;
constexpr int kTruthCellsX = static_cast<int>(kSiteSizeXM / kTruthCellM);
constexpr int kTruthCellsY = static_cast<int>(kSiteSizeYM / kTruthCellM);
constexpr std::size_t kPrepassRays = 4096;
// Rows handed to a worker at a time; small enough to balance, large enough
// that the atomic counter is not contended.
constexpr int kRowsPerChunk = 4;
constexpr std::uint64_t kIdStream = 0x5343414E4944ULL;
constexpr std::uint64_t kNoiseStream = 0x4E4F495345ULL;
constexpr std::uint64_t kContentIdStream = 0x434F4E54454E54ULL;

struct Raster {
  int n_az = 1, n_el = 1;
  double az_start_rad = 0, az_step_rad = 0;  // column c: az_start - c * az_step
  double el_start_rad = 0, el_step_rad = 0;  // row r: el_start - r * el_step
  double step_rad = 0;

  std::size_t rays() const { return static_cast<std::size_t>(n_az) * n_el; }
};

double hfovRad(const LidarParams& p) {
  return p.pan ? 2.0 * std::numbers::pi : p.hfov_deg * kDegToRad;
}

Raster makeRaster(const LidarParams& p, double step_rad) {
  Raster r;
  const double hfov = hfovRad(p);
  const double vfov = p.vfov_deg * kDegToRad;
  if (p.pan) {
    // The full circle: n_az columns at cell centres, so none repeats.
    r.n_az = std::max(8, static_cast<int>(std::lround(hfov / step_rad)));
    r.az_step_rad = hfov / r.n_az;
    r.az_start_rad = std::numbers::pi - 0.5 * r.az_step_rad;
  } else {
    r.n_az = std::max(2, static_cast<int>(std::lround(hfov / step_rad)) + 1);
    r.az_step_rad = hfov / (r.n_az - 1);
    r.az_start_rad = 0.5 * hfov;
  }
  r.n_el = std::max(2, static_cast<int>(std::lround(vfov / step_rad)) + 1);
  r.el_step_rad = vfov / (r.n_el - 1);
  const double el_center = p.pan ? p.sensor_pitch_deg * kDegToRad : 0.0;
  r.el_start_rad = el_center + 0.5 * vfov;
  r.step_rad = step_rad;
  return r;
}

// A raster step that gives about `rays` rays over the field.
double stepForRays(const LidarParams& p, double rays) {
  return std::sqrt(hfovRad(p) * p.vfov_deg * kDegToRad / std::max(rays, 1.0));
}

struct CastOutput {
  std::vector<Eigen::Vector3f> points_s;
  std::vector<SurfaceKind> kinds;
  std::vector<std::uint32_t> truth_cells;  // per point: 0.25 m site cell of the true hit
};

struct CastJob {
  const Site* site;
  const Pose* T_WS;
  const Raster* raster;
  double max_range_m;
  double noise_sigma_m;  // 0: noise-free
  std::uint64_t noise_key;
};

void castRows(const CastJob& job, int row_begin, int row_end, CastOutput& out) {
  const Raster& r = *job.raster;
  const Eigen::Matrix3d R_WS = job.T_WS->rotation.toRotationMatrix();
  const Eigen::Vector3d origin = job.T_WS->translation_m;
  std::vector<double> cos_az(r.n_az), sin_az(r.n_az);
  for (int c = 0; c < r.n_az; ++c) {
    const double az = r.az_start_rad - c * r.az_step_rad;
    cos_az[c] = std::cos(az);
    sin_az[c] = std::sin(az);
  }
  for (int row = row_begin; row < row_end; ++row) {
    const double el = r.el_start_rad - row * r.el_step_rad;
    const double ce = std::cos(el), se = std::sin(el);
    for (int c = 0; c < r.n_az; ++c) {
      const Eigen::Vector3d d_s(ce * cos_az[c], ce * sin_az[c], se);
      const Eigen::Vector3d d_w = R_WS * d_s;
      const auto hit = job.site->castRay(origin, d_w, job.max_range_m);
      if (!hit) continue;
      double range = hit->range_m;
      if (job.noise_sigma_m > 0) {
        const std::uint64_t ray = static_cast<std::uint64_t>(row) * r.n_az + c;
        range += job.noise_sigma_m * gaussianFromHash(hashMix(job.noise_key, ray));
        if (range > job.max_range_m || range <= 0) continue;
      }
      out.points_s.push_back((d_s * range).cast<float>());
      out.kinds.push_back(hit->kind);
      const int ci =
          std::clamp(static_cast<int>(hit->point_w.x() / kTruthCellM), 0, kTruthCellsX - 1);
      const int cj =
          std::clamp(static_cast<int>(hit->point_w.y() / kTruthCellM), 0, kTruthCellsY - 1);
      out.truth_cells.push_back(static_cast<std::uint32_t>(cj * kTruthCellsX + ci));
    }
  }
}

// Casts the whole raster. Rows are split into chunks whose outputs are joined
// in row order, so the result does not depend on `threads`.
CastOutput castRaster(const CastJob& job, unsigned threads) {
  const int n_el = job.raster->n_el;
  const int chunks = (n_el + kRowsPerChunk - 1) / kRowsPerChunk;
  unsigned workers = threads == 0 ? std::max(1u, std::thread::hardware_concurrency()) : threads;
  workers = std::min<unsigned>(workers, static_cast<unsigned>(chunks));
  if (workers <= 1) {
    CastOutput out;
    castRows(job, 0, n_el, out);
    return out;
  }
  std::vector<CastOutput> parts(static_cast<std::size_t>(chunks));
  std::atomic<int> next{0};
  auto work = [&] {
    for (int k = next.fetch_add(1); k < chunks; k = next.fetch_add(1)) {
      castRows(job, k * kRowsPerChunk, std::min(n_el, (k + 1) * kRowsPerChunk),
               parts[static_cast<std::size_t>(k)]);
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  CastOutput out;
  std::size_t total = 0;
  for (const auto& p : parts) total += p.points_s.size();
  out.points_s.reserve(total);
  out.kinds.reserve(total);
  out.truth_cells.reserve(total);
  for (const auto& p : parts) {
    out.points_s.insert(out.points_s.end(), p.points_s.begin(), p.points_s.end());
    out.kinds.insert(out.kinds.end(), p.kinds.begin(), p.kinds.end());
    out.truth_cells.insert(out.truth_cells.end(), p.truth_cells.begin(), p.truth_cells.end());
  }
  return out;
}

ScanTruth truthFromCells(const Site& site, const std::vector<std::uint32_t>& cells) {
  std::vector<std::uint8_t> covered(static_cast<std::size_t>(kTruthCellsX) * kTruthCellsY, 0);
  for (const std::uint32_t c : cells) covered[c] = 1;
  std::size_t count[kTerrainClassCount] = {0, 0, 0};
  std::size_t total = 0;
  for (int cj = 0; cj < kTruthCellsY; ++cj) {
    for (int ci = 0; ci < kTruthCellsX; ++ci) {
      if (!covered[static_cast<std::size_t>(cj) * kTruthCellsX + ci]) continue;
      const TerrainClass zone = site.zoneAt((ci + 0.5) * kTruthCellM, (cj + 0.5) * kTruthCellM);
      ++count[static_cast<int>(zone)];
      ++total;
    }
  }
  ScanTruth truth;
  int best = 0;
  for (int k = 0; k < kTerrainClassCount; ++k) {
    truth.fraction[k] =
        total > 0 ? static_cast<double>(count[k]) / static_cast<double>(total) : 0.0;
    if (count[k] > count[best]) best = k;
  }
  truth.terrain_class = static_cast<TerrainClass>(best);
  return truth;
}

}  // namespace

Status validateLidarParams(const LidarParams& p) {
  auto bad = [](const char* field, const char* detail) {
    return Error::invalid(std::string("lidar.") + field, detail);
  };
  if (p.target_points < 100 || p.target_points > 5'000'000) {
    return bad("target_points", "must be within [100, 5000000]");
  }
  if (!p.pan && (!std::isfinite(p.hfov_deg) || p.hfov_deg < 1 || p.hfov_deg > 180)) {
    return bad("hfov_deg", "must be within [1, 180] degrees (use pan for 360)");
  }
  if (!std::isfinite(p.vfov_deg) || p.vfov_deg < 1 || p.vfov_deg > 170) {
    return bad("vfov_deg", "must be within [1, 170] degrees");
  }
  if (!std::isfinite(p.sensor_pitch_deg) || std::abs(p.sensor_pitch_deg) > 80) {
    return bad("sensor_pitch_deg", "must be within [-80, 80] degrees");
  }
  if (!std::isfinite(p.mast_height_m) || p.mast_height_m < 0.05 || p.mast_height_m > 10) {
    return bad("mast_height_m", "must be within [0.05, 10] m");
  }
  if (!std::isfinite(p.max_range_m) || p.max_range_m < 1 || p.max_range_m > 1000) {
    return bad("max_range_m", "must be within [1, 1000] m");
  }
  if (!std::isfinite(p.noise_sigma_m) || p.noise_sigma_m < 0 || p.noise_sigma_m > 0.5) {
    return bad("noise_sigma_m", "must be within [0, 0.5] m");
  }
  if (p.threads > 256) return bad("threads", "must be within [0, 256]");
  if (p.model.empty() || p.model.size() > 64) return bad("model", "must be 1 to 64 characters");
  return {};
}

Result<RoverPlacement> placeRover(const Site& site, const RoverPose2d& pose,
                                  const LidarParams& params) {
  TA_RETURN_IF_ERROR(validateLidarParams(params));
  if (!std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.yaw_deg)) {
    return Error::invalid("pose", "x, y and yaw must be finite");
  }
  if (!site.contains(pose.x_m, pose.y_m)) {
    // Built with snprintf: GCC 12 at -O3 raises a false -Wrestrict on
    // "literal" + std::string&& (GCC bug 105329), which -Werror turns fatal.
    char where[96];
    std::snprintf(where, sizeof where, "(%g, %g) is outside the 60 m x 30 m site", pose.x_m,
                  pose.y_m);
    return Error::invalid("pose", where);
  }
  const double yaw = pose.yaw_deg * kDegToRad;
  const Eigen::Vector2d fwd(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d left(-fwd.y(), fwd.x());
  // Least squares z = a + b dx + c dy over the footprint (dx, dy from the centre).
  constexpr int kAlong = 6, kAcross = 5;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> samples;
  samples.reserve(kAlong * kAcross);
  for (int a = 0; a < kAlong; ++a) {
    for (int c = 0; c < kAcross; ++c) {
      const double fa = (static_cast<double>(a) / (kAlong - 1) - 0.5) * kRoverLengthM;
      const double fc = (static_cast<double>(c) / (kAcross - 1) - 0.5) * kRoverWidthM;
      const Eigen::Vector2d d = fa * fwd + fc * left;
      const double z = site.heightAt(pose.x_m + d.x(), pose.y_m + d.y());
      const Eigen::Vector3d row(1.0, d.x(), d.y());
      ata += row * row.transpose();
      atb += row * z;
      samples.emplace_back(d.x(), d.y(), z);
    }
  }
  const Eigen::Vector3d abc = ata.ldlt().solve(atb);
  RoverPlacement out;
  out.pose = pose;
  for (const auto& s : samples) {
    out.max_residual_m =
        std::max(out.max_residual_m, std::abs(s.z() - (abc[0] + abc[1] * s.x() + abc[2] * s.y())));
  }
  const Eigen::Vector3d z_r = Eigen::Vector3d(-abc[1], -abc[2], 1.0).normalized();
  const Eigen::Vector3d heading(fwd.x(), fwd.y(), 0.0);
  const Eigen::Vector3d x_r = (heading - heading.dot(z_r) * z_r).normalized();
  const Eigen::Vector3d y_r = z_r.cross(x_r);
  Eigen::Matrix3d R_WR;
  R_WR.col(0) = x_r;
  R_WR.col(1) = y_r;
  R_WR.col(2) = z_r;
  out.T_WR.translation_m = Eigen::Vector3d(pose.x_m, pose.y_m, abc[0]);
  out.T_WR.rotation = Eigen::Quaterniond(R_WR).normalized();
  out.pitch_deg = std::asin(std::clamp(x_r.z(), -1.0, 1.0)) * kRadToDeg;
  out.roll_deg = std::atan2(y_r.z(), z_r.z()) * kRadToDeg;
  out.slope_deg = std::acos(std::clamp(z_r.z(), -1.0, 1.0)) * kRadToDeg;

  out.T_WS.translation_m = out.T_WR.translation_m + params.mast_height_m * z_r;
  Eigen::Quaterniond q_ws = out.T_WR.rotation;
  if (!params.pan) {
    // A rotation of -pitch about y tips S's x axis down for negative pitch.
    q_ws = q_ws * Eigen::Quaterniond(Eigen::AngleAxisd(-params.sensor_pitch_deg * kDegToRad,
                                                       Eigen::Vector3d::UnitY()));
  }
  out.T_WS.rotation = q_ws.normalized();
  return out;
}

ScanPreview previewScan(const Site& site, const RoverPlacement& placement,
                        const LidarParams& params, std::size_t rays) {
  const Raster raster = makeRaster(params, stepForRays(params, static_cast<double>(rays)));
  const CastJob job{&site, &placement.T_WS, &raster, params.max_range_m, 0.0, 0};
  const CastOutput out = castRaster(job, params.threads);
  ScanPreview preview;
  preview.rays = raster.rays();
  preview.hit_fraction =
      static_cast<double>(out.points_s.size()) / static_cast<double>(raster.rays());
  preview.truth = truthFromCells(site, out.truth_cells);
  return preview;
}

Result<SimulatedScan> simulateScan(const Site& site, const ScanRequest& request,
                                   const LidarParams& params) {
  TA_ASSIGN_OR_RETURN(RoverPlacement placement, placeRover(site, request.rover, params));
  const ScanPreview preview = previewScan(site, placement, params, kPrepassRays);
  if (preview.hit_fraction <= 0) {
    return Error::invalid("pose", "the sensor sees no terrain within max_range_m from here");
  }
  const double target = static_cast<double>(params.target_points);
  // Bounds the work when almost everything is sky.
  const double max_rays = 20.0 * target + 10000.0;
  const std::uint64_t noise_key = hashMix(site.params().seed, request.scan_index, kNoiseStream);

  double fraction = preview.hit_fraction;
  Raster raster;
  CastOutput out;
  for (int pass = 0; pass < 2; ++pass) {
    raster = makeRaster(params, stepForRays(params, std::min(max_rays, target / fraction)));
    const CastJob job{&site,    &placement.T_WS, &raster, params.max_range_m, params.noise_sigma_m,
                      noise_key};
    out = castRaster(job, params.threads);
    const double got = static_cast<double>(out.points_s.size());
    if (got == 0 || std::abs(got / target - 1.0) <= 0.08) break;
    fraction = got / static_cast<double>(raster.rays());
  }
  if (out.points_s.empty()) {
    return Error::invalid("pose", "the sensor sees no terrain within max_range_m from here");
  }

  SimulatedScan sim;
  sim.placement = placement;
  sim.azimuth_steps = raster.n_az;
  sim.elevation_steps = raster.n_el;
  sim.step_deg = raster.step_rad * kRadToDeg;
  sim.rays_cast = raster.rays();
  ScanMeta& meta = sim.scan.meta;
  meta.scan_id = deriveScanId(site.params().seed, request.scan_index);
  meta.rover_id = request.rover_id;
  meta.captured_at_ms = request.captured_at_ms;
  meta.T_WS = placement.T_WS;
  meta.sensor.model = params.model;
  meta.sensor.mast_height_m = params.mast_height_m;
  meta.sensor.hfov_deg = params.pan ? 360.0 : params.hfov_deg;
  meta.sensor.vfov_deg = params.vfov_deg;
  meta.sensor.max_range_m = params.max_range_m;
  meta.truth = truthFromCells(site, out.truth_cells);
  sim.scan.cloud.points_s = std::move(out.points_s);
  sim.kinds = std::move(out.kinds);
  return sim;
}

namespace {

// A version-4 UUID (RFC 4122 variant) whose 122 free bits come from `h`.
ScanId uuidFromHash(std::uint64_t h) {
  const std::uint64_t words[2] = {splitmix64(h), splitmix64(h + 1)};
  std::array<std::uint8_t, 16> bytes{};
  for (int b = 0; b < 16; ++b)
    bytes[b] = static_cast<std::uint8_t>(words[b / 8] >> (8 * (7 - b % 8)));
  bytes[6] = static_cast<std::uint8_t>((bytes[6] & 0x0F) | 0x40);  // version 4
  bytes[8] = static_cast<std::uint8_t>((bytes[8] & 0x3F) | 0x80);  // RFC 4122 variant
  return ScanId(bytes);
}

std::uint64_t bitsOf(double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  return bits;
}

std::uint64_t bitsOf(float v) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  return bits;
}

}  // namespace

ScanId deriveScanId(std::uint64_t seed, std::uint64_t scan_index) {
  return uuidFromHash(hashMix(seed, scan_index, kIdStream));
}

ScanId contentScanId(std::uint64_t seed, const Scan& scan) {
  // A stream apart from kIdStream's, so no content hash is an index's.
  std::uint64_t h = hashMix(seed, kContentIdStream);
  for (const char c : scan.meta.rover_id) h = hashMix(h, static_cast<unsigned char>(c));
  h = hashMix(h, static_cast<std::uint64_t>(scan.meta.captured_at_ms));
  const Pose& T = scan.meta.T_WS;
  for (int k = 0; k < 3; ++k) h = hashMix(h, bitsOf(T.translation_m[k]));
  for (const double q : {T.rotation.w(), T.rotation.x(), T.rotation.y(), T.rotation.z()})
    h = hashMix(h, bitsOf(q));
  h = hashMix(h, scan.cloud.size());
  for (const auto& p : scan.cloud.points_s)
    h = hashMix(h, bitsOf(p.x()), (bitsOf(p.y()) << 32) | bitsOf(p.z()));
  for (const float i : scan.cloud.intensity) h = hashMix(h, bitsOf(i));
  return uuidFromHash(h);
}

}  // namespace ta::sim
