-- 0013 (PostgreSQL twin of schema/0013_scan_leases.sql): leases on claimed
-- scans, so that many worker processes share one queue. A claim writes a
-- random token and the time its lease ends; the worker renews the lease
-- while it meshes, and its store, failure or give-back commits only while
-- the row still holds its token. Once a lease has ended any worker may claim
-- the scan again (a new token, one more attempt); the dead one's late store
-- is refused. A 'processing' row from before this has no lease: claimable.
ALTER TABLE scans ADD COLUMN claim_token bytea
  CHECK (claim_token IS NULL OR length(claim_token) = 16);
                                        -- 16 random bytes of the claim that holds the scan
                                        -- while 'processing'; NULL otherwise
ALTER TABLE scans ADD COLUMN lease_expires_at_ms bigint;
                                        -- when that claim's lease ends, Unix epoch ms (UTC);
                                        -- NULL unless 'processing'
