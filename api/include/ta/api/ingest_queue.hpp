#pragma once
// What the api needs of whoever meshes pushed scans (atlasd's meshing pool):
// whether one more scan may be accepted, and a nudge when one was.

#include <cstddef>

namespace ta::api {

class IngestQueue {
 public:
  virtual ~IngestQueue() = default;

  // True when the pool holds as many accepted, unprocessed scans as it
  // takes: a new push is answered 503 with Retry-After (a repeated push of
  // a scan already accepted is still answered as the first time).
  virtual bool full() const = 0;
  // Seconds a refused client should wait before retrying.
  virtual int retryAfterSeconds() const = 0;
  // A new scan was committed to the queue: wake a worker.
  virtual void scanQueued() = 0;
  // Accepted scans not yet stored or failed (for /metrics).
  virtual std::size_t pending() const = 0;
};

}  // namespace ta::api
