#pragma once
// The rover side of a push: a durable outbox of scans on their way to an
// atlasd (`atlas push`). A small SQLite file of its own (schema/outbox/),
// not an atlas: it holds each scan's id, the path of its point file and the
// metadata to send, and where the scan stands. A scan is queued with its id
// before anything is sent, so a retry after a cut link or a restart repeats
// the same push (the server's idempotency key); it is forgotten (its row
// removed) only once the server acknowledged it and then reported it
// stored. One `atlas push` at a time: a writer holds an flock(2) on
// OUTBOX.lock for as long as it is open.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/ids.hpp"
#include "ta/core/result.hpp"
#include "ta/storage/process_lock.hpp"

namespace ta::storage {

class Database;

enum class OutboxState {
  kQueued,    // not yet acknowledged: to be sent (again)
  kAccepted,  // the server answered 202: to be asked until stored or failed
  kFailed,    // the server refused it or failed to mesh it: kept with its error
};

// "queued", "accepted", "failed".
const char* outboxStateName(OutboxState state);

struct OutboxEntry {
  ScanId scan_id;
  std::string points_path;  // absolute
  std::string meta;         // the sidecar JSON sent as the part "meta"
  OutboxState state = OutboxState::kQueued;
  int attempts = 0;                 // tries that did not settle it
  std::int64_t next_try_at_ms = 0;  // not tried before (Unix epoch ms)
  std::string last_error;           // empty when none
  std::int64_t queued_at_ms = 0;
  std::int64_t updated_at_ms = 0;
};

struct OutboxCounts {
  std::size_t queued = 0, accepted = 0, failed = 0;
};

class Outbox {
 public:
  // Opens (or creates) the outbox at `path` for sending, applying its
  // migrations, and locks it against a second writer: flock(2) on
  // `path`.lock, which then names the holder (pid, start time). Errors:
  // kBusy ("outbox") naming the holder when another process has it open;
  // kIo when the file cannot be made; kCorrupt when it is not an outbox.
  static Result<std::unique_ptr<Outbox>> open(const std::string& path);

  // Opens an existing outbox read-only, without the lock (`atlas push
  // --status` beside a running push). Errors: kNotFound when there is none.
  static Result<std::unique_ptr<Outbox>> openForReading(const std::string& path);

  ~Outbox();
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;

  const std::string& path() const { return path_; }

  // Queues a scan, due now. A scan id already in the outbox (queued,
  // accepted or failed) or forgotten once stored is left as it is and
  // false returned; true when queued.
  Result<bool> enqueue(const ScanId& id, const std::string& points_path, const std::string& meta,
                       std::int64_t now_ms);

  // The scan in `state` due first (next_try_at_ms <= now_ms, oldest first),
  // or nothing.
  Result<std::optional<OutboxEntry>> nextDue(OutboxState state, std::int64_t now_ms);

  // The earliest next_try_at_ms of the scans still on their way (queued or
  // accepted; or only those in `state`), or nothing when there are none:
  // the outbox is drained.
  Result<std::optional<std::int64_t>> earliestTry(std::optional<OutboxState> state = {});

  // queued -> accepted (the 202), due at once to be asked about.
  Status markAccepted(const ScanId& id, std::int64_t now_ms);
  // accepted -> queued (the server no longer knows it): sent again, due now.
  Status requeue(const ScanId& id, const std::string& why, std::int64_t now_ms);
  // Same state, tried again at `next_try_at_ms`; attempts + 1.
  Status retryLater(const ScanId& id, std::int64_t next_try_at_ms, const std::string& why,
                    std::int64_t now_ms);
  // Same state, asked again at `next_try_at_ms`, not counted as a failed
  // try (the server has it and is not done yet).
  Status deferTo(const ScanId& id, std::int64_t next_try_at_ms, const std::string& why,
                 std::int64_t now_ms);
  // -> failed, kept with `why`.
  Status markFailed(const ScanId& id, const std::string& why, std::int64_t now_ms);
  // Removes a stored scan's row, keeping its id among the stored (enqueue).
  Status forget(const ScanId& id, std::int64_t now_ms);

  Result<OutboxCounts> counts();
  // Every scan not yet forgotten, in queue order.
  Result<std::vector<OutboxEntry>> entries();

 private:
  Outbox(std::string path, std::optional<ProcessLock> lock, std::unique_ptr<Database> db);
  // Runs a one-row UPDATE of scan `id` (bound last); kNotFound when no row changed.
  Status changeOne(const std::string& sql, const ScanId& id, std::int64_t at_ms,
                   const std::string& why, std::int64_t now_ms);

  std::string path_;
  std::optional<ProcessLock> lock_;  // a writer's (none: read-only); released after the connection
  std::unique_ptr<Database> db_;
};

}  // namespace ta::storage
