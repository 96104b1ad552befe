-- 0002: the durable ingest queue. A scan is committed here (raw points and
-- all) before the client hears "accepted"; a worker then claims it, meshes
-- it and stores its submap in one transaction that also marks it done.
CREATE TABLE scans (
  id              INTEGER PRIMARY KEY,  -- the atlas's own row id; queue order
  scan_id         BLOB NOT NULL UNIQUE CHECK (length(scan_id) = 16),
                                        -- client UUID (16 bytes): the idempotency key
  rover_id        TEXT NOT NULL,        -- who pushed it
  captured_at_ms  INTEGER NOT NULL,     -- capture time, Unix epoch ms (UTC)
  received_at_ms  INTEGER NOT NULL,     -- when the atlas committed it
  sidecar         TEXT NOT NULL,        -- the metadata as canonical sidecar JSON
                                        -- (pose T_WS, sensor info, truth): sidecar.hpp
  point_count     INTEGER NOT NULL CHECK (point_count >= 0),
  payload_sha256  BLOB NOT NULL CHECK (length(payload_sha256) = 32),
                                        -- SHA-256 of sidecar + uncompressed points:
                                        -- a retry with other content is a conflict,
                                        -- and a checksum of the stored raw scan
  status          TEXT NOT NULL CHECK (status IN ('queued', 'processing', 'done', 'failed')),
  error           TEXT,                 -- why it failed ("stage: detail"), else NULL
  attempts        INTEGER NOT NULL DEFAULT 0,  -- times a worker claimed it
  updated_at_ms   INTEGER NOT NULL      -- last status change
) STRICT;

-- The raw points, apart from the queue rows so that reading a row's status
-- never walks a blob's overflow pages. A scan whose points retention dropped
-- has no row here.
CREATE TABLE scan_points (
  scan_row        INTEGER PRIMARY KEY REFERENCES scans (id),
  points          BLOB NOT NULL         -- zstd-compressed 'ta-points-1' layout
                                        -- (storage/src/raw_points.hpp)
) STRICT;

-- Workers claim the oldest queued scan; recovery finds 'processing' ones.
CREATE INDEX scans_by_status ON scans (status, id);
