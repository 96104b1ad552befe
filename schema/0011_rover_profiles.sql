-- 0011: named rover profiles (issue 23): the limits of one vehicle that
-- turn terrain measures into costs and routes (ta/traverse/profile.hpp,
-- whose RoverProfile has one field per column, spelled the same in the JSON
-- of /v1/profiles and the flags of `atlas profile set`). Cost maps, routes
-- and route checks name one with profile=NAME. Cached costs are keyed by a
-- profile's values, not its name, so an edit is seen by the next request.
--
-- The ranges below are validateProfile's; storage checks them first and
-- names the field, and these CHECKs only keep other writers honest. The
-- program's user_version and atlas_info 'schema_version' are set by the
-- migration runner (storage/src/atlas.cpp), as for every file here.
CREATE TABLE rover_profiles (
  name            TEXT PRIMARY KEY CHECK (length(name) BETWEEN 1 AND 64),
                                        -- [A-Za-z0-9_.-], not starting with '.'
                                        -- (validateProfileName)
  max_slope_deg   REAL NOT NULL CHECK (max_slope_deg > 0 AND max_slope_deg <= 60),
                                        -- steepest ground stood on: tilt of the least-squares
                                        -- plane of the floor within radius_m, degrees
  max_step_m      REAL NOT NULL CHECK (max_step_m > 0 AND max_step_m <= 2),
                                        -- highest step a wheel climbs: max - min floor height
                                        -- within wheel_m, metres
  max_roughness_m REAL NOT NULL CHECK (max_roughness_m > 0 AND max_roughness_m <= 2),
                                        -- largest distance of the floor from that plane, metres
  radius_m        REAL NOT NULL CHECK (radius_m >= 0.2 AND radius_m <= 5),
                                        -- footprint radius: measures are taken over it and
                                        -- lethal cells inflated by it, metres
  height_m        REAL NOT NULL CHECK (height_m > 0 AND height_m <= 10),
                                        -- height needed under a ceiling, metres
  wheel_m         REAL NOT NULL CHECK (wheel_m >= 0.1 AND wheel_m <= 2),
                                        -- span a step is measured over, metres
  version         INTEGER NOT NULL CHECK (version >= 1),
                                        -- 1 when made, one more at every edit
  updated_at_ms   INTEGER NOT NULL      -- Unix ms of the last edit (0 for the shipped row)
) STRICT;

-- The profile every atlas ships with: RoverProfile's defaults.
INSERT INTO rover_profiles (name, max_slope_deg, max_step_m, max_roughness_m, radius_m, height_m,
                            wheel_m, version, updated_at_ms)
VALUES ('default', 20, 0.2, 0.15, 0.5, 1.0, 0.3, 1, 0);
