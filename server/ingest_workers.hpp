#pragma once
// atlasd's meshing pool: a few threads, apart from the ones that answer
// requests, that take pushed scans from the atlas's durable queue and turn
// them into submaps (storage::processNextScan, the same path as `atlas
// ingest`). A 500,000-point scan keeps a worker for seconds; queries never
// wait for it.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "ta/api/ingest_queue.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

namespace ta::server {

struct IngestConfig {
  int workers = 1;                // meshing threads; 0: other processes mesh (`atlas worker`)
  std::size_t queue_limit = 256;  // accepted, unprocessed scans before pushes get 503
  storage::IngestParams params;   // meshing parameters and max attempts
};

// How much lower than the server's other threads a meshing worker runs
// (nice steps): region queries stay fast while scans mesh; on an idle
// machine meshing is as fast as before.
inline constexpr int kMeshWorkerNiceSteps = 10;

class IngestWorkers final : public api::IngestQueue {
 public:
  // What happened to one scan, for the log and the metrics.
  using OutcomeLog = std::function<void(const storage::ProcessOutcome&)>;
  using ErrorLog = std::function<void(const Error&)>;

  // `atlas` must outlive the workers.
  IngestWorkers(storage::Atlas& atlas, IngestConfig config, OutcomeLog on_outcome,
                ErrorLog on_error);
  ~IngestWorkers() override;
  IngestWorkers(const IngestWorkers&) = delete;
  IngestWorkers& operator=(const IngestWorkers&) = delete;

  // Puts scans a crash left 'processing' back in the queue (or fails those
  // out of attempts; Atlas::recoverInterrupted, which leaves the claims of
  // live workers in other processes alone), counts what is queued and starts
  // the threads, which mesh the backlog first. With no meshing threads
  // (workers 0) one thread counts what is pending from the atlas every
  // second instead, so the queue limit follows the other processes' work.
  // Returns how many scans were recovered.
  Result<std::size_t> start();

  // Stops claiming; each worker finishes the scan it holds (so nothing is
  // left half-done to count against its attempts); then joins. Scans still
  // queued stay queued for the next start.
  void stop();

  bool full() const override;
  int retryAfterSeconds() const override;
  void scanQueued() override;

  // Accepted scans not yet stored or failed (approximate under concurrent
  // pushes; resynchronised whenever the queue is found empty).
  std::size_t pending() const override { return pending_.load(); }

 private:
  void run();
  void watch();

  storage::Atlas& atlas_;
  IngestConfig config_;
  OutcomeLog on_outcome_;
  ErrorLog on_error_;
  std::atomic<std::size_t> pending_{0};
  std::atomic<std::size_t> busy_{0};            // workers holding a scan
  std::atomic<double> mean_scan_seconds_{2.0};  // smoothed, for Retry-After
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;     // under mutex_
  std::uint64_t pushes_ = 0;  // under mutex_: scanQueued calls, so no wake-up is lost
  std::vector<std::thread> threads_;
};

}  // namespace ta::server
