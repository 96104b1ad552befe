#include "ta/meshing/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <unordered_map>
#include <vector>

#include "ta/meshing/surface_proof.hpp"

namespace ta::meshing {
namespace {

class StageClock {
 public:
  explicit StageClock(MeshingReport& report)
      : report_(report), start_(Clock::now()), last_(start_) {}

  void lap(const char* stage) {
    const auto now = Clock::now();
    report_.stages.push_back({stage, std::chrono::duration<double>(now - last_).count()});
    report_.total_seconds = std::chrono::duration<double>(now - start_).count();
    last_ = now;
  }

 private:
  using Clock = std::chrono::steady_clock;
  MeshingReport& report_;
  Clock::time_point start_, last_;
};

// The intensity of each full-resolution vertex: the point it is (vertex i
// was triangulation vertex kept_index[i], input point source_index[that]).
void carryIntensity(const PointCloud& cloud, const std::vector<std::uint32_t>& source_index,
                    const std::vector<std::uint32_t>& kept_index, Mesh& full_resolution) {
  full_resolution.intensity.resize(full_resolution.vertices_s.size());
  for (std::size_t i = 0; i < kept_index.size(); ++i)
    full_resolution.intensity[i] = cloud.intensity[source_index[kept_index[i]]];
}

// The final mesh's intensity, from the full-resolution vertex each of its
// vertices is (decimation collapses onto vertices, never moves them, and no
// two full-resolution vertices share a position: duplicates were merged).
void carryIntensity(const Mesh& full_resolution, Mesh& mesh) {
  if (!full_resolution.hasIntensity()) return;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> at;
  const auto key = [](const Eigen::Vector3f& p) {
    std::uint32_t b[3];
    std::memcpy(b, p.data(), sizeof b);
    return (std::uint64_t{b[0]} * 0x9E3779B97F4A7C15ull) ^ (std::uint64_t{b[1]} << 21) ^
           (std::uint64_t{b[2]} * 0xC2B2AE3D27D4EB4Full);
  };
  at.reserve(full_resolution.vertices_s.size());
  for (std::uint32_t v = 0; v < full_resolution.vertices_s.size(); ++v)
    at[key(full_resolution.vertices_s[v])].push_back(v);
  mesh.intensity.assign(mesh.vertices_s.size(), 0.0f);
  for (std::size_t i = 0; i < mesh.vertices_s.size(); ++i) {
    const auto found = at.find(key(mesh.vertices_s[i]));
    if (found == at.end()) continue;
    for (const std::uint32_t v : found->second) {
      if (full_resolution.vertices_s[v] == mesh.vertices_s[i]) {
        mesh.intensity[i] = full_resolution.intensity[v];
        break;
      }
    }
  }
}

MeshedScan finishStatistics(MeshedScan& out, const Scan& scan, const MeshingParams& params,
                            StageClock& clock) {
  carryIntensity(out.full_resolution, out.mesh);
  out.statistics = computeStatistics(out.mesh, out.full_resolution, scan.meta.T_WS,
                                     scan.meta.sensor, params.statistics, params.threads);
  clock.lap("statistics");
  return std::move(out);
}

}  // namespace

Status validateMeshingParams(const MeshingParams& params) {
  TA_RETURN_IF_ERROR(validateCropParams(params.crop, "crop"));
  TA_RETURN_IF_ERROR(validateShadowParams(params.shadow, "shadow"));
  TA_RETURN_IF_ERROR(validateDecimationParams(params.decimation, "decimation"));
  TA_RETURN_IF_ERROR(validateStatisticsParams(params.statistics, "statistics"));
  if (params.threads < 1 || params.threads > 256)
    return Error::invalid("threads", "must be within [1, 256]");
  // Each round proves at most 32 triangles again; past a few hundred rounds
  // that is most of a large mesh, and no figure gets tighter for it.
  if (params.surface_refine_rounds < 0 || params.surface_refine_rounds > 1000)
    return Error::invalid("surface_refine_rounds", "must be within [0, 1000]");
  return {};
}

Result<MeshedScan> meshScan(const Scan& scan, const MeshingParams& params) {
  TA_RETURN_IF_ERROR(validateMeshingParams(params));
  TA_RETURN_IF_ERROR(validateSensorInfo(scan.meta.sensor, "sensor"));
  TA_RETURN_IF_ERROR(validatePose(scan.meta.T_WS, "pose"));
  MeshedScan out;
  StageClock clock(out.report);

  CropParams crop = params.crop;
  crop.max_range_m = std::min(crop.max_range_m, scan.meta.sensor.max_range_m);
  TA_ASSIGN_OR_RETURN(Triangulation triangulation,
                      triangulateScan(scan.cloud, crop, params.threads));
  out.report.triangulation = triangulation.report;
  // Only the intensity maps vertices back to input points; without it, drop
  // the map before the decimation, the stage that needs the most memory.
  const bool with_intensity = scan.cloud.hasIntensity();
  if (!with_intensity) std::vector<std::uint32_t>().swap(triangulation.source_index);
  clock.lap("triangulate");

  std::vector<std::uint32_t> kept_index;
  out.report.shadow = removeShadowTriangles(triangulation.mesh, params.shadow,
                                            with_intensity ? &kept_index : nullptr, params.threads);
  if (triangulation.mesh.triangles.empty()) {
    return Error::invalid("shadow", "no triangle is left after the shadow filter (" +
                                        std::to_string(out.report.shadow.triangles_before) +
                                        " removed)");
  }
  clock.lap("shadow");

  out.full_resolution = std::move(triangulation.mesh);
  if (with_intensity) {
    carryIntensity(scan.cloud, triangulation.source_index, kept_index, out.full_resolution);
  }
  DecimationParams decimation = params.decimation;
  decimation.threads = params.threads;
  decimation.surface_check = decimation.surface_check || params.prove_surface;
  decimation.surface_check_incidence_deg = params.shadow.max_incidence_deg;
  TA_ASSIGN_OR_RETURN(out.report.decimation, decimate(out.full_resolution, out.mesh, decimation));
  clock.lap("decimate");

  if (!params.prove_surface) return finishStatistics(out, scan, params, clock);
  // Direction (b), proven and enforced: where a triangle is not proven, the
  // reference triangles under it are kept as they are (their vertices never
  // removed) and the decimation runs again, until all are proven.
  SurfaceProofParams proof_params;
  proof_params.bound_m = out.report.decimation.bound_m;
  proof_params.threads = params.threads;
  proof_params.refine_rounds = params.surface_refine_rounds;
  const auto proof_start = std::chrono::steady_clock::now();
  // A repair leaves most triangles as they were: their proofs are kept.
  SurfaceProofCache proven;
  SurfaceProof proof = proveSurfaceBound(out.mesh, out.full_resolution, proof_params, &proven);
  std::vector<std::uint8_t> keep;
  int repairs = 0;
  const std::size_t vertices_before = out.report.decimation.vertices_before;
  while (!proof.unproven_triangles.empty()) {
    keep.resize(out.full_resolution.vertices_s.size(), 0);
    // The few vertices under the worst points first; where those are kept
    // already, every one under the unproven triangles; then all.
    bool grew = false;
    for (const auto* list : {&proof.restore_first, &proof.restore_vertices}) {
      for (const auto v : *list) {
        grew = grew || !keep[v];
        keep[v] = 1;
      }
      if (grew) break;
    }
    if (!grew || repairs == kMaxSurfaceRepairs) std::fill(keep.begin(), keep.end(), 1);
    ++repairs;
    // The kept vertices hold the last mesh's own: remove all the others it
    // can, so the parts that held come out as sparse as before rather than
    // squeezed to make room for the kept ones.
    const auto kept = static_cast<double>(std::count(keep.begin(), keep.end(), 1));
    const double inputs = static_cast<double>(std::max<std::size_t>(vertices_before, 1));
    DecimationParams again = decimation;
    again.target_ratio = std::clamp(1.0 - kept / inputs, 0.0, decimation.target_ratio);
    TA_ASSIGN_OR_RETURN(out.report.decimation,
                        decimate(out.full_resolution, out.mesh, again, keep));
    proof = proveSurfaceBound(out.mesh, out.full_resolution, proof_params, &proven);
    if (repairs > kMaxSurfaceRepairs) break;  // everything kept: the reference itself
  }
  // A repair decimates toward a target of its own: the report says whether
  // the scan's target was met.
  if (repairs > 0) {
    out.report.decimation.stopped_by_bound =
        out.report.decimation.achieved_ratio < decimation.target_ratio - 1e-9;
  }
  out.report.decimation.surface_error_proven_m = proof.proven_m;
  out.report.decimation.surface_error_attained_m = proof.attained_m;
  out.report.decimation.surface_triangles_unproven = proof.unproven_triangles.size();
  out.report.decimation.surface_repairs = repairs;
  out.report.decimation.surface_kept_vertices =
      static_cast<std::size_t>(std::count(keep.begin(), keep.end(), 1));
  out.report.decimation.surface_proof_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - proof_start).count();
  clock.lap("surface_proof");
  return finishStatistics(out, scan, params, clock);
}

}  // namespace ta::meshing
