-- 0004 (PostgreSQL twin of schema/0004_site_dem.sql): the site's anchor on
-- its body and the coarse a-priori DEM.
CREATE TABLE site (
  id              bigint PRIMARY KEY CHECK (id = 1),  -- one site per atlas
  name            text NOT NULL,
  body            text NOT NULL,        -- 'Mars', 'Moon', 'Earth'
  latitude_deg    double precision NOT NULL,  -- of the W origin, planetocentric
  longitude_deg   double precision NOT NULL,  -- east-positive
  height_m        double precision NOT NULL,  -- above the body's reference surface
  crs             text NOT NULL,        -- the body's CRS, e.g. 'IAU_2015:49900';
                                        -- W is a local east-north-up frame there
  updated_at_ms   bigint NOT NULL
);

CREATE TABLE dem (
  id              bigint PRIMARY KEY CHECK (id = 1),  -- one coarse DEM per atlas
  x0_m            double precision NOT NULL,  -- W x of the grid's lower-left corner
  y0_m            double precision NOT NULL,  -- W y of the grid's lower-left corner
  cell_m          double precision NOT NULL CHECK (cell_m > 0),
  ncols           bigint NOT NULL CHECK (ncols > 0),
  nrows           bigint NOT NULL CHECK (nrows > 0),
  tile_cells      bigint NOT NULL CHECK (tile_cells > 0),  -- side of a full tile
  source          text NOT NULL,        -- file it was imported from
  imported_at_ms  bigint NOT NULL
);

-- SQLite's WITHOUT ROWID (rows kept in primary-key order) has no
-- counterpart: a PostgreSQL table is a heap with its primary key's index.
CREATE TABLE dem_tiles (
  col0            bigint NOT NULL,      -- first column and row (row 0 = south)
  row0            bigint NOT NULL,
  cols            bigint NOT NULL,
  rows            bigint NOT NULL,
  heights         bytea NOT NULL,       -- float32 LE, row-major, NaN = nodata
  PRIMARY KEY (col0, row0)
);
