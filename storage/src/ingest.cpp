#include "ta/storage/ingest.hpp"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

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
  if (!(params.lease_s * 1000.0 >= static_cast<double>(kMinLeaseMs) &&
        params.lease_s * 1000.0 <= static_cast<double>(kMaxLeaseMs))) {
    return Error::invalid("lease_s", "must be within " + std::to_string(kMinLeaseMs / 1000.0) +
                                         ".." + std::to_string(kMaxLeaseMs / 1000) + " s");
  }
  auto s = meshing::validateMeshingParams(meshingParamsFor(params));
  if (!s.ok()) {
    Error e = std::move(s).takeError();
    e.where = "meshing." + e.where;
    return e;
  }
  return {};
}

ClaimParams claimParamsFor(const IngestParams& params) {
  return {static_cast<std::int64_t>(std::llround(params.lease_s * 1000.0)), params.max_attempts};
}

namespace {

// Renews a claim's lease every lease / 3 on a thread of its own while it
// lives (the scan meshes, then is stored). A renewal the atlas refuses (the
// claim lost) ends it: the store will be refused too. One that fails
// otherwise (busy, I/O) is tried again at the next beat, well inside the
// lease.
class LeaseRenewer {
 public:
  LeaseRenewer(Atlas& atlas, const ClaimedScan& claimed, std::int64_t lease_ms)
      : thread_([this, &atlas, id = claimed.scan.meta.scan_id, token = claimed.token, lease_ms] {
          std::unique_lock lock(mu_);
          while (!cv_.wait_for(lock, std::chrono::milliseconds(lease_ms / 3),
                               [this] { return stop_; })) {
            lock.unlock();
            const Status renewed = atlas.renewLease(id, token, lease_ms);
            lock.lock();
            if (!renewed.ok() && renewed.error().code == ErrorCode::kConflict) return;
          }
        }) {}
  ~LeaseRenewer() {
    {
      std::lock_guard lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  LeaseRenewer(const LeaseRenewer&) = delete;
  LeaseRenewer& operator=(const LeaseRenewer&) = delete;

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;  // under mu_
  std::thread thread_;
};

}  // namespace

Result<ProcessOutcome> processClaimed(Atlas& atlas, const ClaimedScan& claimed,
                                      const IngestParams& params) {
  TA_RETURN_IF_ERROR(validateIngestParams(params));
  const LeaseRenewer renewer(atlas, claimed, claimParamsFor(params).lease_ms);
  const ClaimToken& token = claimed.token;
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
    TA_RETURN_IF_ERROR(atlas.failScan(out.scan_id, token, "remesh parameters: " + e.message()));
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
    TA_RETURN_IF_ERROR(atlas.failScan(out.scan_id, token, e.message()));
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
  source.claim = token;
  auto stored = atlas.storeSubmap(source, *meshed);
  if (stored.ok()) {
    out.submap = std::move(stored).value();
    return out;
  }
  Error e = std::move(stored).takeError();
  if (e.code == ErrorCode::kInvalid || e.code == ErrorCode::kInternal) {
    // Nothing a retry would change (e.g. the bound not met after encoding).
    TA_RETURN_IF_ERROR(atlas.failScan(out.scan_id, token, e.message()));
    out.failure = std::move(e);
    return out;
  }
  if (e.code != ErrorCode::kConflict) {
    if (claimed.attempts >= params.max_attempts) {
      static_cast<void>(atlas.failScan(
          out.scan_id, token,
          "gave up after " + std::to_string(claimed.attempts) + " attempts: " + e.message()));
    } else {
      static_cast<void>(atlas.releaseClaim(out.scan_id, token));
    }
  }
  return e;
}

Result<std::optional<ProcessOutcome>> processNextScan(
    Atlas& atlas, const IngestParams& params,
    const std::function<void(const ClaimedScan&)>& on_claimed) {
  TA_RETURN_IF_ERROR(validateIngestParams(params));
  auto claimed = atlas.claimNextScan(claimParamsFor(params));
  if (!claimed.ok()) {
    if (claimed.error().code != ErrorCode::kCorrupt) return std::move(claimed).takeError();
    ProcessOutcome out;
    out.failure = claimed.error();
    return std::optional<ProcessOutcome>(std::move(out));
  }
  if (!claimed->has_value()) return std::optional<ProcessOutcome>();
  if (on_claimed) on_claimed(**claimed);
  TA_ASSIGN_OR_RETURN(ProcessOutcome out, processClaimed(atlas, **claimed, params));
  return std::optional<ProcessOutcome>(std::move(out));
}

void runIngestWorker(Atlas& atlas, const IngestParams& params, const IngestWorkerHooks& hooks) {
  while (hooks.keep_claiming()) {
    const auto started = std::chrono::steady_clock::now();
    auto next = processNextScan(atlas, params, hooks.on_claimed);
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
