// Levels of detail of submaps (levels.hpp, schema/0010).
#include "levels.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "atlas_impl.hpp"
#include "hash.hpp"
#include "submap_columns.hpp"

namespace ta::storage {

std::size_t coarsestLevelWithin(const std::vector<SubmapLevel>& levels, double max_error_m) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < levels.size(); ++i) {
    if (levels[i].measuredErrorM() <= max_error_m) best = i;
  }
  return best;
}

std::vector<EncodedLevel> encodeLevels(const std::vector<meshing::MeshLevel>& levels,
                                       double quantization_share) {
  std::vector<EncodedLevel> out;
  for (const auto& level : levels) {
    const auto& r = level.report;
    if (!(r.surface_error_proven_m > 0) || r.surface_triangles_unproven != 0) continue;
    auto encoding = encodeDraco(level.mesh, quantization_share * level.max_error_m);
    if (!encoding.ok()) continue;
    auto decoded = decodeDraco(encoding->bytes, "level");
    if (!decoded.ok()) continue;
    const auto surface =
        decodedSurfaceError(r.surface_error_proven_m, level.mesh, *encoding, *decoded);
    // The same sum for direction (a), from the exact pre-Draco figure (which
    // is never 0 for a real level; decodedSurfaceError wants it positive).
    const auto points = decodedSurfaceError(std::max(r.measured_max_error_m, 1e-12), level.mesh,
                                            *encoding, *decoded);
    if (!surface || !points || *surface > level.max_error_m || *points > level.max_error_m)
      continue;
    EncodedLevel e;
    e.max_error_m = level.max_error_m;
    e.vertices = decoded->vertexCount();
    e.triangles = decoded->triangleCount();
    e.point_error_m = *points;
    e.surface_error_m = *surface;
    e.encoding = std::move(encoding).value();
    out.push_back(std::move(e));
  }
  return out;
}

Status writeLevels(Database& db, SubmapId id, const std::vector<EncodedLevel>& levels) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("DELETE FROM submap_levels WHERE submap_id = ?"));
  st->bind(1, id.value);
  TA_RETURN_IF_ERROR(st->run());
  return addLevels(db, id, levels);
}

Status addLevels(Database& db, SubmapId id, const std::vector<EncodedLevel>& levels) {
  for (const auto& level : levels) {
    TA_ASSIGN_OR_RETURN(
        Query st,
        db.prepare("INSERT INTO submap_levels (submap_id, max_error_m, point_error_m, "
                   "surface_error_m, vertices, triangles, position_bits, quantization_error_m, "
                   "mesh_draco, mesh_sha256) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
    const Sha256Digest checksum = sha256(level.encoding.bytes);
    Binder b(*st);
    b(id.value)(level.max_error_m)(level.point_error_m)(level.surface_error_m);
    b(level.vertices)(level.triangles)(level.encoding.position_bits);
    b(level.encoding.quantization_error_m);
    b.blob(level.encoding.bytes).blob(digestView(checksum));
    TA_RETURN_IF_ERROR(st->run());
  }
  return {};
}

Result<std::vector<SubmapLevel>> readCoarseLevels(Database& db, SubmapId id) {
  TA_ASSIGN_OR_RETURN(
      Query st, db.prepare("SELECT max_error_m, point_error_m, surface_error_m, vertices, "
                           "triangles, position_bits, quantization_error_m, length(mesh_draco) "
                           "FROM submap_levels WHERE submap_id = ? ORDER BY max_error_m"));
  st->bind(1, id.value);
  std::vector<SubmapLevel> out;
  for (;;) {
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) break;
    SubmapLevel l;
    l.coarse = true;
    l.max_error_m = st->columnDouble(0);
    l.point_error_m = st->columnDouble(1);
    l.surface_error_m = st->columnDouble(2);
    l.vertices = static_cast<std::size_t>(st->columnInt(3));
    l.triangles = static_cast<std::size_t>(st->columnInt(4));
    l.position_bits = static_cast<int>(st->columnInt(5));
    l.quantization_error_m = st->columnDouble(6);
    l.mesh_bytes = static_cast<std::size_t>(st->columnInt(7));
    out.push_back(l);
  }
  return out;
}

std::vector<SubmapLevel> levelsOf(const SubmapRecord& r, std::vector<SubmapLevel> coarse) {
  SubmapLevel own;
  own.max_error_m = r.max_error_m;
  own.point_error_m = r.point_error_m;
  own.surface_error_m = r.surface_error_m;
  own.vertices = r.counts.vertices;
  own.triangles = r.counts.triangles;
  own.mesh_bytes = r.mesh_bytes;
  own.position_bits = r.position_bits;
  own.quantization_error_m = r.quantization_error_m;
  coarse.insert(coarse.begin(), own);
  return coarse;
}

std::string levelWhere(SubmapId id, double max_error_m) {
  char s[64];
  std::snprintf(s, sizeof s, "submap %lld level %g", static_cast<long long>(id.value), max_error_m);
  return s;
}

Result<std::string> loadLevelBlob(Database& db, SubmapId id, double max_error_m) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT mesh_draco, mesh_sha256 FROM submap_levels "
                                           "WHERE submap_id = ? AND max_error_m = ?"));
  st->bind(1, id.value).bind(2, max_error_m);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::notFound("max_error_m", levelWhere(id, max_error_m) + " is not stored");
  std::string blob(st->columnBlob(0));
  if (st->columnBlob(1) != digestView(sha256(blob)))
    return Error::corrupt(levelWhere(id, max_error_m), "level blob fails its checksum");
  return blob;
}

std::string formatLevelMaxErrors(const std::vector<double>& max_errors_m) {
  std::string out;
  for (const double e : max_errors_m) {
    char s[32];
    std::snprintf(s, sizeof s, "%.17g", e);
    if (!out.empty()) out += ' ';
    out += s;
  }
  return out;
}

Result<std::vector<double>> parseLevelMaxErrors(const std::string& value) {
  std::vector<double> out;
  std::istringstream in(value);
  std::string word;
  while (in >> word) {
    char* end = nullptr;
    const double e = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0')
      return Error::corrupt("atlas_info", "level_max_errors_m holds '" + value + "'");
    out.push_back(e);
  }
  if (!validateLevelMaxErrors(out).ok())
    return Error::corrupt("atlas_info", "level_max_errors_m holds '" + value + "'");
  return out;
}

Status validateLevelMaxErrors(const std::vector<double>& max_errors_m) {
  if (max_errors_m.size() > 8) return Error::invalid("level_max_errors_m", "at most 8 levels");
  double below = 0;
  for (const double e : max_errors_m) {
    if (!std::isfinite(e) || !(e > below) || e > 10)
      return Error::invalid("level_max_errors_m",
                            "each must be within (0, 10] m and over the one before");
    below = e;
  }
  return {};
}

Result<std::vector<double>> readLevelMaxErrors(Database& db) {
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("SELECT value FROM atlas_info WHERE key = 'level_max_errors_m'"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::vector<double>{};
  return parseLevelMaxErrors(st->columnText(0));
}

// ---- Atlas ---------------------------------------------------------------------

Result<std::vector<SubmapLevel>> Atlas::submapLevels(SubmapId id) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(SubmapRecord record, loadSubmap(r.db(), id));
  TA_ASSIGN_OR_RETURN(auto coarse, readCoarseLevels(r.db(), id));
  return levelsOf(record, std::move(coarse));
}

Result<Atlas::LevelDraco> Atlas::submapLevelDraco(SubmapId id, double max_error_m) {
  if (!std::isfinite(max_error_m) || !(max_error_m > 0))
    return Error::invalid("max_error_m", "must be a finite number of metres over 0");
  // One reader for the record, the list and the blob: one snapshot.
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  Transaction tx(r.db(), Transaction::kDeferred);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(SubmapRecord record, loadSubmap(r.db(), id));
  TA_ASSIGN_OR_RETURN(auto coarse, readCoarseLevels(r.db(), id));
  const auto levels = levelsOf(record, std::move(coarse));
  LevelDraco out;
  out.level = levels[coarsestLevelWithin(levels, max_error_m)];
  if (out.level.coarse) {
    TA_ASSIGN_OR_RETURN(out.draco, loadLevelBlob(r.db(), id, out.level.max_error_m));
  } else {
    TA_ASSIGN_OR_RETURN(out.draco, loadVerifiedBlob(r.db(), id));
  }
  return out;
}

Result<Atlas::LevelMesh> Atlas::submapLevelMesh(SubmapId id, double max_error_m) {
  TA_ASSIGN_OR_RETURN(LevelDraco blob, submapLevelDraco(id, max_error_m));
  LevelMesh out;
  out.level = blob.level;
  const std::string where = blob.level.coarse ? levelWhere(id, blob.level.max_error_m)
                                              : "submap " + std::to_string(id.value);
  TA_ASSIGN_OR_RETURN(out.mesh_s, decodeDraco(blob.draco, where));
  return out;
}

Result<std::vector<double>> Atlas::levelMaxErrors() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return readLevelMaxErrors(r.db());
}

Status Atlas::setLevelMaxErrors(const std::vector<double>& max_errors_m) {
  TA_RETURN_IF_ERROR(validateLevelMaxErrors(max_errors_m));
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("INSERT INTO atlas_info (key, value) "
                                              "VALUES ('level_max_errors_m', ?) ON CONFLICT "
                                              "(key) DO UPDATE SET value = excluded.value"));
  const std::string value = formatLevelMaxErrors(max_errors_m);
  st->bind(1, std::string_view(value));
  TA_RETURN_IF_ERROR(st->run());
  return tx.commit();
}

}  // namespace ta::storage
