-- 0005: API tokens and terrain classification models.
CREATE TABLE api_tokens (
  id              INTEGER PRIMARY KEY,
  name            TEXT NOT NULL UNIQUE, -- who holds it, e.g. 'rover-1', 'ops-alice'
  role            TEXT NOT NULL CHECK (role IN ('rover', 'operator', 'admin')),
  token_sha256    BLOB NOT NULL UNIQUE CHECK (length(token_sha256) = 32),
                                        -- SHA-256 of the token; the token itself
                                        -- is never stored
  created_at_ms   INTEGER NOT NULL,
  revoked_at_ms   INTEGER               -- NULL while valid
) STRICT;

CREATE TABLE class_models (
  version         INTEGER PRIMARY KEY,  -- 1, 2, ...; submaps.class_model_version
  params          TEXT NOT NULL,        -- the model as JSON (features, weights, scaling)
  created_at_ms   INTEGER NOT NULL,
  active          INTEGER NOT NULL DEFAULT 0 CHECK (active IN (0, 1)),
  note            TEXT NOT NULL DEFAULT ''  -- how it was trained
) STRICT;

-- At most one active model.
CREATE UNIQUE INDEX class_models_one_active ON class_models (active) WHERE active = 1;
