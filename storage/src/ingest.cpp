#include "ta/storage/ingest.hpp"

#include <chrono>
#include <optional>

#include "ta/storage/quantization_share.hpp"

namespace ta::storage {

std::string softwareVersion() {
  return std::string("terrain-atlas ") + TA_VERSION;
}

meshing::MeshingParams meshingParamsFor(const IngestParams& params) {
  meshing::MeshingParams m = params.meshing;
  m.decimation.reserved_error_m =
      quantizationBudgetM(params.quantization_share, m.decimation.max_error_m);
  m.levels.reserved_share = params.quantization_share;
  return m;
}

Status validateIngestParams(const IngestParams& params) {
  TA_RETURN_IF_ERROR(validateQuantizationShare(params.quantization_share));
  if (params.max_attempts < 1 || params.max_attempts > 100) {
    return Error::invalid("max_attempts", "must be within 1..100");
  }
  auto s = meshing::validateMeshingParams(meshingParamsFor(params));
  if (!s.ok()) {
    Error e = std::move(s).takeError();
    e.where = "meshing." + e.where;
    return e;
  }
  return {};
}

Result<ProcessOutcome> processClaimed(Atlas& atlas, const ClaimedScan& claimed,
                                      const IngestParams& params) {
  TA_RETURN_IF_ERROR(validateIngestParams(params));
  // A remesh of a submap still there keeps its current pose (a copy of the
  // scan, made only then: remeshes are rare).
  std::optional<Scan> moved;
  if (claimed.current_T_WS) {
    moved = claimed.scan;
    moved->meta.T_WS = *claimed.current_T_WS;
  }
  const Scan& scan = moved ? *moved : claimed.scan;
  ProcessOutcome out;
  out.scan_id = scan.meta.scan_id;
  IngestParams asked = params;
  if (claimed.remesh.target_ratio)
    asked.meshing.decimation.target_ratio = *claimed.remesh.target_ratio;
  if (claimed.remesh.max_error_m)
    asked.meshing.decimation.max_error_m = *claimed.remesh.max_error_m;
  if (claimed.remesh.max_range_m) asked.meshing.crop.max_range_m = *claimed.remesh.max_range_m;
  if (auto s = validateIngestParams(asked); !s.ok()) {
    // The api checks a remesh's parameters; a row written otherwise fails here.
    Error e = std::move(s).takeError();
    TA_RETURN_IF_ERROR(atlas.failScan(out.scan_id, "remesh parameters: " + e.message()));
    out.failure = std::move(e);
    return out;
  }
  meshing::MeshingParams meshing = meshingParamsFor(asked);
  meshing.levels.max_error_m.clear();
  if (params.levels) {
    TA_ASSIGN_OR_RETURN(const std::vector<double> levels, atlas.levelMaxErrors());
    for (const double e : levels) {
      if (meshing::levelFits(meshing, e)) meshing.levels.max_error_m.push_back(e);
    }
  }

  auto meshed = meshing::meshScan(scan, meshing);
  if (!meshed.ok()) {
    Error e = std::move(meshed).takeError();
    TA_RETURN_IF_ERROR(atlas.failScan(out.scan_id, e.message()));
    out.failure = std::move(e);
    return out;
  }
  out.report = meshed->report;
  SubmapSource source;
  source.meta = scan.meta;
  source.input_points = scan.cloud.size();
  source.decimation = meshing.decimation;
  source.software = params.software.empty() ? softwareVersion() : params.software;
  // Classified in the commit, from the statistics stored, so a stored
  // submap has its class when a model exists. A model that cannot be parsed
  // leaves the submap unclassified rather than hold up the queue; `atlas
  // classify` labels it once a good model is active.
  source.classify = true;
  auto stored = atlas.storeSubmap(source, *meshed);
  if (stored.ok()) {
    out.submap = std::move(stored).value();
    return out;
  }
  Error e = std::move(stored).takeError();
  if (e.code == ErrorCode::kInvalid || e.code == ErrorCode::kInternal) {
    // Nothing a retry would change (e.g. the bound not met after encoding).
    TA_RETURN_IF_ERROR(atlas.failScan(out.scan_id, e.message()));
    out.failure = std::move(e);
    return out;
  }
  if (e.code != ErrorCode::kConflict) {
    if (claimed.attempts >= params.max_attempts) {
      static_cast<void>(atlas.failScan(
          out.scan_id,
          "gave up after " + std::to_string(claimed.attempts) + " attempts: " + e.message()));
    } else {
      static_cast<void>(atlas.releaseClaim(out.scan_id));
    }
  }
  return e;
}

Result<std::optional<ProcessOutcome>> processNextScan(Atlas& atlas, const IngestParams& params) {
  TA_RETURN_IF_ERROR(validateIngestParams(params));
  auto claimed = atlas.claimNextScan();
  if (!claimed.ok()) {
    if (claimed.error().code != ErrorCode::kCorrupt) return std::move(claimed).takeError();
    ProcessOutcome out;
    out.failure = claimed.error();
    return std::optional<ProcessOutcome>(std::move(out));
  }
  if (!claimed->has_value()) return std::optional<ProcessOutcome>();
  TA_ASSIGN_OR_RETURN(ProcessOutcome out, processClaimed(atlas, **claimed, params));
  return std::optional<ProcessOutcome>(std::move(out));
}

void runIngestWorker(Atlas& atlas, const IngestParams& params, const IngestWorkerHooks& hooks) {
  while (hooks.keep_claiming()) {
    const auto started = std::chrono::steady_clock::now();
    auto next = processNextScan(atlas, params);
    if (!next.ok()) {
      if (!hooks.on_error(next.error())) return;
    } else if (!next->has_value()) {
      if (!hooks.on_empty()) return;
    } else {
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      hooks.on_outcome(**next, seconds);
    }
  }
}

}  // namespace ta::storage
