-- 0016: a count of the changes to the submaps table, for a server that keeps
-- every submap's key and box in memory to answer region queries
-- (storage/src/submap_key_index.hpp): SQLite's data_version says that some
-- connection committed, this row whether any submap changed with it, so the
-- scan queue's commits during an ingest keep the copy standing. Triggers
-- bump it in the writing transaction, whoever writes. Like the R*Tree, it is
-- SQLite's alone and made by the atlas, never copied; PostgreSQL answers
-- region queries from its GiST index and keeps nothing in memory.
CREATE TABLE submap_changes (n INTEGER NOT NULL) STRICT;
INSERT INTO submap_changes VALUES (0);
CREATE TRIGGER submap_changes_insert AFTER INSERT ON submaps BEGIN
  UPDATE submap_changes SET n = n + 1;
END;
CREATE TRIGGER submap_changes_update AFTER UPDATE ON submaps BEGIN
  UPDATE submap_changes SET n = n + 1;
END;
CREATE TRIGGER submap_changes_delete AFTER DELETE ON submaps BEGIN
  UPDATE submap_changes SET n = n + 1;
END;
