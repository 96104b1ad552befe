#pragma once
// The one orchestrator that turns a queued scan into a stored submap; the
// server's meshing pool and `atlas ingest` both call it:
//   claim -> meshScan (pure) -> Draco encode -> decode + measure -> one commit.

#include <functional>
#include <optional>
#include <string>

#include "ta/core/result.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::storage {

struct IngestParams {
  // decimation.max_error_m is the promise; decimation.reserved_error_m is
  // replaced by quantization_share * max_error_m, the part Draco may use.
  meshing::MeshingParams meshing;
  double quantization_share = 0.1;  // (0, 0.5]: 1.5 mm of 1.5 cm by default
  int max_attempts = 3;             // claims of one scan before it is failed
  // How long a claim holds the scan without a renewal (schema/0013): the
  // worker renews it every lease_s / 3 while the scan meshes, and a worker
  // that dies loses the scan to another once it ends. Seconds, within the
  // atlas's kMinLeaseMs..kMaxLeaseMs.
  double lease_s = 30.0;
  // Levels of detail (schema/0010): true makes the atlas's
  // (Atlas::levelMaxErrors, those over the scan's own bound), replacing
  // meshing.levels.max_error_m; false makes none, whatever the atlas says
  // (tests that are not about levels, to stay quick).
  bool levels = true;
  std::string software;  // provenance; empty: softwareVersion()
};

// Checks ranges; errors name the field ("meshing.decimation.max_error_m",
// "quantization_share", "max_attempts", "lease_s").
Status validateIngestParams(const IngestParams& params);

// params.meshing with decimation.reserved_error_m set by the quantization
// share (ta/storage/quantization_share.hpp), and levels.reserved_share to
// the share: what the pipeline runs with (levels.max_error_m as given).
meshing::MeshingParams meshingParamsFor(const IngestParams& params);

// "terrain-atlas <version>", recorded with every submap.
std::string softwareVersion();

struct ProcessOutcome {
  ScanId scan_id;
  std::optional<SubmapRecord> submap;  // stored
  std::optional<Error> failure;        // the scan was marked failed (bad scan)
  meshing::MeshingReport report;       // when meshing ran
};

// How a worker claims with `params` (its lease and attempts).
ClaimParams claimParamsFor(const IngestParams& params);

// Meshes a claimed scan and stores its submap, renewing the claim's lease
// every params.lease_s / 3 from a thread of its own until it is done. A scan
// the pipeline refuses (too few points, nothing left after the shadow
// filter...) is marked failed with the reason and reported in `failure`, not
// as an error. A storage failure (busy, I/O) puts the scan back in the queue,
// or fails it once it has been claimed max_attempts times, and is returned as
// the error. A claim that no longer holds (its lease ended and another
// worker took the scan) stores and fails nothing: kConflict ("lease").
Result<ProcessOutcome> processClaimed(Atlas& atlas, const ClaimedScan& claimed,
                                      const IngestParams& params);

// Claims the oldest claimable scan (Atlas::claimNextScan) and processes it;
// nothing when there is none. `on_claimed`, when set, hears of the claim
// before meshing starts (a worker's log). A raw scan that cannot be read
// back (kCorrupt) is failed by the claim and returned as a failure outcome.
Result<std::optional<ProcessOutcome>> processNextScan(
    Atlas& atlas, const IngestParams& params,
    const std::function<void(const ClaimedScan&)>& on_claimed = {});

// What an ingest worker's loop (runIngestWorker) asks of the one running it.
// Each hook is called on the worker's thread; all four must be set, but
// on_claimed.
struct IngestWorkerHooks {
  // Before each claim; false ends the loop (a stop was asked).
  std::function<bool()> keep_claiming;
  // A scan was stored or failed (ProcessOutcome), in `seconds` of wall time.
  std::function<void(const ProcessOutcome& outcome, double seconds)> on_outcome;
  // processNextScan failed (busy, I/O: the scan went back to the queue, or
  // failed once out of attempts). True claims again once the hook returns
  // (it may wait first, to back off); false ends the loop.
  std::function<bool(const Error& error)> on_error;
  // The queue was empty. True claims again once the hook returns (it waits
  // for work first); false ends the loop.
  std::function<bool()> on_empty;
  // A scan was claimed; meshing it starts (optional).
  std::function<void(const ClaimedScan& claimed)> on_claimed;
};

// The loop of one ingest worker, for the server's meshing pool and `atlas
// ingest` alike: claim the oldest queued scan, mesh and store it
// (processNextScan), report, again, until a hook ends it. Threads, waiting
// and counting stay with the caller, in its hooks.
void runIngestWorker(Atlas& atlas, const IngestParams& params, const IngestWorkerHooks& hooks);

}  // namespace ta::storage
