#include "ingest_workers.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>

namespace ta::server {

IngestWorkers::IngestWorkers(storage::Atlas& atlas, IngestConfig config, OutcomeLog on_outcome,
                             ErrorLog on_error)
    : atlas_(atlas),
      config_(std::move(config)),
      on_outcome_(std::move(on_outcome)),
      on_error_(std::move(on_error)) {}

IngestWorkers::~IngestWorkers() {
  stop();
}

Result<std::size_t> IngestWorkers::start() {
  TA_RETURN_IF_ERROR(storage::validateIngestParams(config_.params));
  TA_ASSIGN_OR_RETURN(const std::size_t recovered,
                      atlas_.recoverInterrupted(config_.params.max_attempts));
  TA_ASSIGN_OR_RETURN(const auto summary, atlas_.summary());
  pending_ = summary.scans_queued + summary.scans_processing;
  for (int i = 0; i < config_.workers; ++i) threads_.emplace_back([this] { run(); });
  if (config_.workers == 0) threads_.emplace_back([this] { watch(); });
  return recovered;
}

void IngestWorkers::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

bool IngestWorkers::full() const {
  return pending_.load() >= config_.queue_limit;
}

int IngestWorkers::retryAfterSeconds() const {
  // Long enough for a worker to free a place, short enough to keep the link busy.
  const double per_worker = mean_scan_seconds_.load() / std::max(1, config_.workers);
  return static_cast<int>(std::clamp(std::ceil(per_worker), 1.0, 60.0));
}

void IngestWorkers::scanQueued() {
  pending_.fetch_add(1);
  {
    std::lock_guard lock(mutex_);
    ++pushes_;
  }
  wake_.notify_one();
}

void IngestWorkers::watch() {
  using namespace std::chrono_literals;
  // Other processes mesh (`atlas worker`): what is pending is what the atlas
  // says, read again every second.
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, 1s, [this] { return stopping_; })) {
    lock.unlock();
    const auto summary = atlas_.summary();
    if (summary.ok()) pending_ = summary->scans_queued + summary->scans_processing;
    lock.lock();
  }
}

void IngestWorkers::run() {
  using namespace std::chrono_literals;
  // Queries stay fast while scans mesh: on a busy machine a query's thread
  // runs before a meshing one. Linux's nice is per thread; the worker's goes
  // kMeshWorkerNiceSteps past the process's (a failure leaves it as it is).
  errno = 0;
  const int nice_now = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));
  if (errno == 0) {
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()),
                      std::min(19, nice_now + kMeshWorkerNiceSteps));
  }
  std::uint64_t pushes_seen = 0;
  storage::IngestWorkerHooks hooks;
  hooks.keep_claiming = [&] {
    std::lock_guard lock(mutex_);
    if (stopping_) return false;
    pushes_seen = pushes_;
    busy_.fetch_add(1);
    return true;
  };
  hooks.on_outcome = [&](const storage::ProcessOutcome& outcome, double seconds) {
    busy_.fetch_sub(1);
    mean_scan_seconds_ = 0.8 * mean_scan_seconds_.load() + 0.2 * seconds;
    // Never below zero: a scan pushed by another process was not counted.
    std::size_t p = pending_.load();
    while (p > 0 && !pending_.compare_exchange_weak(p, p - 1)) {
    }
    if (on_outcome_) on_outcome_(outcome);
  };
  hooks.on_error = [&](const Error& error) {
    busy_.fetch_sub(1);
    // The atlas is busy or failing: the scan went back to the queue (or
    // failed for good); back off rather than spin on it.
    std::unique_lock lock(mutex_);
    if (on_error_) on_error_(error);
    wake_.wait_for(lock, 1s, [this] { return stopping_; });
    return true;
  };
  hooks.on_empty = [&] {
    busy_.fetch_sub(1);
    // Empty: what is pending now is what other workers hold. Wake on a
    // push, or look again in a second (scans queued by `atlas ingest`).
    std::unique_lock lock(mutex_);
    pending_ = busy_.load();
    wake_.wait_for(lock, 1s, [&] { return stopping_ || pushes_ != pushes_seen; });
    return true;
  };
  storage::runIngestWorker(atlas_, config_.params, hooks);
}

}  // namespace ta::server
