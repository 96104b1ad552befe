-- 0015 (PostgreSQL twin of schema/0015_change_notices.sql): change notices,
-- so that every server of an atlas hears what another committed (long polls
-- wake, caches drop what changed). Triggers send them, so every writer is
-- heard, atlasd or an offline `atlas` tool alike. pg_notify inside the
-- writing transaction is delivered when it commits and never when it rolls
-- back; identical notices of one transaction arrive once. Channel
-- 'ta_atlas'; the payload names what changed: '<table>:<id>' for a row of
-- scans or submaps, '<table>' for the others (storage/change_feed.hpp). A
-- notice is a hint to look again, never the state itself: readers decide by
-- what the database holds.

-- One notice per row: '<table>:<id>'.
CREATE FUNCTION ta_notice_row() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP = 'DELETE' THEN
    PERFORM pg_notify('ta_atlas', TG_TABLE_NAME || ':' || OLD.id);
  ELSE
    PERFORM pg_notify('ta_atlas', TG_TABLE_NAME || ':' || NEW.id);
  END IF;
  RETURN NULL;
END $$;

-- One notice per statement: '<table>'.
CREATE FUNCTION ta_notice_table() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  PERFORM pg_notify('ta_atlas', TG_TABLE_NAME);
  RETURN NULL;
END $$;

CREATE TRIGGER scans_notice_insert_delete AFTER INSERT OR DELETE ON scans
  FOR EACH ROW EXECUTE FUNCTION ta_notice_row();
-- A lease renewal (lease_expires_at_ms alone, every third of a lease) is no
-- change a client sees.
CREATE TRIGGER scans_notice_update AFTER UPDATE ON scans
  FOR EACH ROW WHEN (OLD.status IS DISTINCT FROM NEW.status
                     OR OLD.updated_at_ms IS DISTINCT FROM NEW.updated_at_ms
                     OR OLD.error IS DISTINCT FROM NEW.error
                     OR OLD.attempts IS DISTINCT FROM NEW.attempts)
  EXECUTE FUNCTION ta_notice_row();
CREATE TRIGGER submaps_notice AFTER INSERT OR UPDATE OR DELETE ON submaps
  FOR EACH ROW EXECUTE FUNCTION ta_notice_row();

CREATE TRIGGER scan_points_notice AFTER INSERT OR UPDATE OR DELETE ON scan_points
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER submap_meshes_notice AFTER INSERT OR UPDATE OR DELETE ON submap_meshes
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER submap_levels_notice AFTER INSERT OR UPDATE OR DELETE ON submap_levels
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER submap_heights_notice AFTER INSERT OR UPDATE OR DELETE ON submap_heights
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER graph_edges_notice AFTER INSERT OR UPDATE OR DELETE ON graph_edges
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER site_notice AFTER INSERT OR UPDATE OR DELETE ON site
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER dem_notice AFTER INSERT OR UPDATE OR DELETE ON dem
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER dem_tiles_notice AFTER INSERT OR UPDATE OR DELETE ON dem_tiles
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER api_tokens_notice AFTER INSERT OR UPDATE OR DELETE ON api_tokens
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER class_models_notice AFTER INSERT OR UPDATE OR DELETE ON class_models
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
CREATE TRIGGER rover_profiles_notice AFTER INSERT OR UPDATE OR DELETE ON rover_profiles
  FOR EACH STATEMENT EXECUTE FUNCTION ta_notice_table();
