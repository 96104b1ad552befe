-- 0011 (PostgreSQL twin of schema/0011_rover_profiles.sql): named rover
-- profiles (issue 23): the limits of one vehicle that turn terrain measures
-- into costs and routes (ta/traverse/profile.hpp, whose RoverProfile has one
-- field per column, spelled the same in the JSON of /v1/profiles and the
-- flags of `atlas profile set`). Cached costs are keyed by a profile's
-- values, not its name, so an edit is seen by the next request. The ranges
-- are validateProfile's; storage checks them first and names the field.
CREATE TABLE rover_profiles (
  name            text PRIMARY KEY CHECK (length(name) BETWEEN 1 AND 64),
                                        -- [A-Za-z0-9_.-], not starting with '.'
  max_slope_deg   double precision NOT NULL CHECK (max_slope_deg > 0 AND max_slope_deg <= 60),
                                        -- steepest ground stood on, degrees
  max_step_m      double precision NOT NULL CHECK (max_step_m > 0 AND max_step_m <= 2),
                                        -- highest step a wheel climbs within wheel_m, metres
  max_roughness_m double precision NOT NULL CHECK (max_roughness_m > 0 AND max_roughness_m <= 2),
                                        -- largest distance of the floor from its plane, metres
  radius_m        double precision NOT NULL CHECK (radius_m >= 0.2 AND radius_m <= 5),
                                        -- footprint radius, metres
  height_m        double precision NOT NULL CHECK (height_m > 0 AND height_m <= 10),
                                        -- height needed under a ceiling, metres
  wheel_m         double precision NOT NULL CHECK (wheel_m >= 0.1 AND wheel_m <= 2),
                                        -- span a step is measured over, metres
  version         bigint NOT NULL CHECK (version >= 1),
                                        -- 1 when made, one more at every edit
  updated_at_ms   bigint NOT NULL       -- Unix ms of the last edit (0 for the shipped row)
);

-- The profile every atlas ships with: RoverProfile's defaults.
INSERT INTO rover_profiles (name, max_slope_deg, max_step_m, max_roughness_m, radius_m, height_m,
                            wheel_m, version, updated_at_ms)
VALUES ('default', 20, 0.2, 0.15, 0.5, 1.0, 0.3, 1, 0);
