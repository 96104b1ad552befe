-- 0016 (PostgreSQL twin of schema/0016_submap_changes.sql): nothing. The
-- count of submap changes serves a SQLite atlas's keys in memory; on
-- PostgreSQL region queries ask the GiST index each time, and a row every
-- submap write updated would queue the writers of several hosts behind it.
SELECT 1;
