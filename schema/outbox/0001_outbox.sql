-- outbox 0001: the rover side of a push (`atlas push`, storage/outbox.hpp).
-- A scan is queued here with its id before anything is sent, and is removed
-- (forgotten) only once the server has acknowledged it (202) and later
-- reported it stored; a scan the server refused or failed to mesh stays,
-- with the server's words. A small file beside the scans: it holds paths
-- and the metadata sent, never the points.
CREATE TABLE outbox (
  id              INTEGER PRIMARY KEY,  -- queue order
  scan_id         TEXT NOT NULL UNIQUE CHECK (length(scan_id) = 36),
                                        -- canonical UUID text: the push's idempotency key
  points_path     TEXT NOT NULL,        -- the point file, absolute, read again at each send
  meta            TEXT NOT NULL,        -- the sidecar JSON sent as the part "meta",
                                        -- fixed when queued
  state           TEXT NOT NULL CHECK (state IN ('queued', 'accepted', 'failed')),
                                        -- queued: not yet acknowledged; accepted: 202
                                        -- received, waiting for stored or failed;
                                        -- failed: refused or failed by the server, kept
  attempts        INTEGER NOT NULL DEFAULT 0,  -- sends and polls that did not settle it
  next_try_at_ms  INTEGER NOT NULL,     -- not tried before this (Unix epoch ms): the backoff
  last_error      TEXT,                 -- why the last try did not settle it, or why it
                                        -- failed (the server's problem detail)
  queued_at_ms    INTEGER NOT NULL,     -- when it was queued
  updated_at_ms   INTEGER NOT NULL      -- last change of state or error
) STRICT;

-- The sender takes the next due scan of a state.
CREATE INDEX outbox_by_state ON outbox (state, next_try_at_ms, id);

-- The scans forgotten once stored: their ids alone, so that a folder looked
-- at again (`atlas push --watch`, or the same push run again) does not send
-- them a second time.
CREATE TABLE stored (
  scan_id         TEXT PRIMARY KEY CHECK (length(scan_id) = 36),  -- canonical UUID text
  stored_at_ms    INTEGER NOT NULL      -- when the server confirmed it stored
) STRICT, WITHOUT ROWID;
