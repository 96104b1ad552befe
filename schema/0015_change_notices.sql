-- 0015: change notices, so that every server of an atlas hears what another
-- committed (long polls wake, caches drop what changed). SQLite stores
-- nothing for them: a SQLite atlas is served by one process, whose writer
-- connection collects the rows each transaction touches (sqlite3's update
-- hook, storage/src/database.cpp) and tells this process's listeners once
-- the transaction has committed. Other processes writing the file (the
-- offline `atlas` tools) are not heard; long polls re-read the database at
-- an interval for them. The PostgreSQL twin sends the same notices from
-- triggers, heard by every connection that listens.
SELECT 1;
