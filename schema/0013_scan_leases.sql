-- 0013: leases on claimed scans, so that many worker processes (atlasd's
-- meshing pool, `atlas worker` beside it) share one queue. A claim writes a
-- random token and the time its lease ends; the worker renews the lease
-- while it meshes, and its store, failure or give-back commits only while
-- the row still holds its token. A worker that dies stops renewing: once the
-- lease has ended any worker may claim the scan again (a new token, one more
-- attempt), and the dead one's late store, if any, is refused. A 'processing'
-- row from before this migration has no lease: it is claimable at once.
ALTER TABLE scans ADD COLUMN claim_token BLOB CHECK (claim_token IS NULL OR length(claim_token) = 16);
                                        -- 16 random bytes of the claim that holds the scan
                                        -- while 'processing'; NULL otherwise
ALTER TABLE scans ADD COLUMN lease_expires_at_ms INTEGER;
                                        -- when that claim's lease ends, Unix epoch ms (UTC);
                                        -- NULL unless 'processing'
