-- 0004: the site's anchor on its body and the coarse a-priori DEM.
CREATE TABLE site (
  id              INTEGER PRIMARY KEY CHECK (id = 1),  -- one site per atlas
  name            TEXT NOT NULL,
  body            TEXT NOT NULL,        -- 'Mars', 'Moon', 'Earth'
  latitude_deg    REAL NOT NULL,        -- of the W origin, planetocentric
  longitude_deg   REAL NOT NULL,        -- east-positive
  height_m        REAL NOT NULL,        -- above the body's reference surface
  crs             TEXT NOT NULL,        -- the body's CRS, e.g. 'IAU_2015:49900';
                                        -- W is a local east-north-up frame there
  updated_at_ms   INTEGER NOT NULL
) STRICT;

CREATE TABLE dem (
  id              INTEGER PRIMARY KEY CHECK (id = 1),  -- one coarse DEM per atlas
  x0_m            REAL NOT NULL,        -- W x of the grid's lower-left corner
  y0_m            REAL NOT NULL,        -- W y of the grid's lower-left corner
  cell_m          REAL NOT NULL CHECK (cell_m > 0),
  ncols           INTEGER NOT NULL CHECK (ncols > 0),
  nrows           INTEGER NOT NULL CHECK (nrows > 0),
  tile_cells      INTEGER NOT NULL CHECK (tile_cells > 0),  -- side of a full tile
  source          TEXT NOT NULL,        -- file it was imported from
  imported_at_ms  INTEGER NOT NULL
) STRICT;

CREATE TABLE dem_tiles (
  col0            INTEGER NOT NULL,     -- first column and row (row 0 = south)
  row0            INTEGER NOT NULL,
  cols            INTEGER NOT NULL,
  rows            INTEGER NOT NULL,
  heights         BLOB NOT NULL,        -- float32 LE, row-major, NaN = nodata
  PRIMARY KEY (col0, row0)
) STRICT, WITHOUT ROWID;
