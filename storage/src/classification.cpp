// Terrain classification in the atlas: the active model, re-labelling
// submaps, and class maps over ground cells (atlas.hpp "Classification").
#include <algorithm>
#include <cmath>

#include "atlas_impl.hpp"
#include "draco_codec.hpp"

namespace ta::storage {
namespace {

// Cell measures of this many submap versions stay in memory (a 91-scan
// campaign at 2 m holds ~60 cells per submap: a few hundred kB in all).
constexpr std::size_t kCellsCacheEntries = 4096;
// Submaps re-labelled per transaction.
constexpr std::size_t kRelabelBatch = 256;

bool sameClass(const std::optional<SubmapClass>& a, const SubmapClass& b) {
  return a && a->terrain_class == b.terrain_class && a->probability == b.probability &&
         a->model_version == b.model_version;
}

}  // namespace

SubmapClass classOf(const ActiveModel& model, const meshing::ScanStatistics& statistics) {
  const terrain::ScanClassification c = terrain::classifyScan(model.model, statistics);
  SubmapClass out;
  out.terrain_class = c.terrain_class;
  out.probability = c.probability;
  out.model_version = model.version;
  return out;
}

Status writeSubmapClass(Database& db, SubmapId id, const SubmapClass& c) {
  TA_ASSIGN_OR_RETURN(
      Query st, db.prepare("UPDATE submaps SET class = ?, p_flat = ?, p_hill = ?, p_obstacles = ?, "
                           "class_model_version = ? WHERE id = ?"));
  st->bind(1, std::string_view(terrainClassName(c.terrain_class)));
  st->bind(2, c.probability[0]).bind(3, c.probability[1]).bind(4, c.probability[2]);
  st->bind(5, std::int64_t{c.model_version}).bind(6, id.value);
  return st->run();
}

Status classifyStored(Atlas::Impl& impl, Database& db, SubmapId id,
                      const meshing::ScanStatistics& statistics) {
  auto model = activeModelIn(impl, db);
  if (!model.ok()) {
    if (model.error().code == ErrorCode::kCorrupt) return {};
    return std::move(model).takeError();
  }
  if (!*model) return {};
  return writeSubmapClass(db, id, classOf(**model, statistics));
}

Result<std::shared_ptr<const ActiveModel>> activeModelIn(Atlas::Impl& impl, Database& db) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT version FROM class_models WHERE active = 1"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::shared_ptr<const ActiveModel>();
  const int version = static_cast<int>(st->columnInt(0));
  {
    std::lock_guard lock(impl.model_mu);
    if (impl.model_cache && impl.model_cache->version == version) return impl.model_cache;
  }
  TA_ASSIGN_OR_RETURN(Query pq,
                      db.prepare("SELECT params, params_sha256 IS NOT NULL AND params_sha256 = "
                                 "ta_sha256(params) FROM class_models WHERE version = ?"));
  pq->bind(1, std::int64_t{version});
  TA_ASSIGN_OR_RETURN(const bool prow, pq->step());
  if (!prow)
    return Error::internal("model", "active model " + std::to_string(version) + " vanished");
  // Checked before it parses: a flipped digit of a weight still parses.
  if (pq->columnInt(1) != 1) {
    return Error::corrupt("model " + std::to_string(version), "parameters fail their checksum");
  }
  auto parsed = terrain::parseTerrainModel(pq->columnText(0));
  if (!parsed.ok()) {
    return Error::corrupt("model " + std::to_string(version),
                          "stored parameters do not parse: " + parsed.error().message());
  }
  auto model = std::make_shared<ActiveModel>();
  model->version = version;
  model->model = std::move(parsed).value();
  std::lock_guard lock(impl.model_mu);
  impl.model_cache = model;
  return std::shared_ptr<const ActiveModel>(model);
}

namespace {

constexpr std::string_view kDefaultModelNote =
    "the default model shipped with terrain-atlas (meshing/terrain/models/default_model.json)";

Result<int> defaultModelRevisionIn(Database& db) {
  TA_ASSIGN_OR_RETURN(
      Query st, db.prepare("SELECT value FROM atlas_info WHERE key = 'default_model_revision'"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  // Atlases from before the revision was kept hold revision 1, if any.
  if (!row) return 1;
  const std::string v = st->columnText(0);
  if (v.empty() || v.size() > 6 || v.find_first_not_of("0123456789") != std::string::npos)
    return Error::corrupt("atlas_info", "default_model_revision is '" + v + "', not a number");
  return std::stoi(v);
}

Status insertDefaultModel(Database& db, bool first) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare("INSERT INTO class_models (version, params, created_at_ms, active, note) "
                 "VALUES ((SELECT coalesce(max(version), 0) + 1 FROM class_models), ?, ?, 1, ?)"));
  const std::string note = first ? std::string(kDefaultModelNote)
                                 : std::string(kDefaultModelNote) + ", revision " +
                                       std::to_string(terrain::kDefaultModelRevision);
  st->bind(1, terrain::defaultTerrainModelJson()).bind(2, nowMs()).bind(3, note);
  return st->run();
}

}  // namespace

Result<bool> installDefaultModel(Database& db) {
  Transaction tx(db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  // The shipped model is checked by the tests; were it broken, open fails
  // naming it rather than start an atlas that cannot classify.
  TA_RETURN_IF_ERROR(terrain::defaultTerrainModel());
  std::int64_t models = 0;
  {
    TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT count(*) FROM class_models"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    models = row ? st->columnInt(0) : 0;
  }
  bool upgraded = false;
  if (models == 0) {
    TA_RETURN_IF_ERROR(insertDefaultModel(db, true));
  } else {
    TA_ASSIGN_OR_RETURN(const int revision, defaultModelRevisionIn(db));
    if (revision >= terrain::kDefaultModelRevision) return false;
    // An older shipped default is replaced through the model-change path
    // (a new version, active; the caller re-labels). A model the operator
    // trained stays: only they can retrain it on today's statistics.
    TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT note FROM class_models WHERE active = 1"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    const bool shipped =
        row && std::string_view(st->columnText(0)).substr(0, kDefaultModelNote.size()) ==
                   kDefaultModelNote;
    if (shipped) {
      TA_RETURN_IF_ERROR(db.exec("UPDATE class_models SET active = 0 WHERE active = 1"));
      TA_RETURN_IF_ERROR(insertDefaultModel(db, false));
      upgraded = true;
    }
  }
  TA_RETURN_IF_ERROR(
      db.exec("INSERT INTO atlas_info (key, value) VALUES ('default_model_revision', '" +
              std::to_string(terrain::kDefaultModelRevision) +
              "') ON CONFLICT (key) DO UPDATE SET value = excluded.value"));
  TA_RETURN_IF_ERROR(tx.commit());
  return upgraded;
}

Result<std::optional<ActiveModel>> Atlas::activeTerrainModel() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(auto model, activeModelIn(*impl_, r.db()));
  if (!model) return std::optional<ActiveModel>();
  return std::optional<ActiveModel>(*model);
}

Result<ClassModel> Atlas::addTerrainModel(const std::string& params_json, const std::string& note) {
  TA_RETURN_IF_ERROR(terrain::parseTerrainModel(params_json));
  return addModel(params_json, note, true);
}

Result<RelabelReport> Atlas::relabelSubmaps(const CheckProgress& progress) {
  RelabelReport report;
  std::shared_ptr<const ActiveModel> model;
  std::size_t total = 0;
  {
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    TA_ASSIGN_OR_RETURN(model, activeModelIn(*impl_, r.db()));
    if (!model) return Error::notFound("model", "the atlas has no active model (atlas train)");
    TA_ASSIGN_OR_RETURN(Query st, r.db().prepare("SELECT count(*) FROM submaps"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    total = row ? static_cast<std::size_t>(st->columnInt(0)) : 0;
  }
  report.model_version = model->version;
  std::int64_t after = 0;
  while (true) {
    TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
    Transaction tx(*w.db, Transaction::kImmediate);
    TA_RETURN_IF_ERROR(tx.begun());
    std::vector<SubmapRecord> batch;
    {
      TA_ASSIGN_OR_RETURN(Query st,
                          w.db->prepare("SELECT " + submapColumns() +
                                        " FROM submaps s WHERE s.id > ? ORDER BY s.id LIMIT ?"));
      st->bind(1, after).bind(2, static_cast<std::int64_t>(kRelabelBatch));
      TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) -> Status {
        TA_ASSIGN_OR_RETURN(SubmapRecord record, submapFromRow(row));
        batch.push_back(std::move(record));
        return {};
      }));
    }
    if (batch.empty()) break;
    const std::int64_t now = nowMs();
    for (const SubmapRecord& s : batch) {
      const SubmapClass c = classOf(*model, s.statistics);
      ++report.class_counts[static_cast<std::size_t>(c.terrain_class)];
      if (sameClass(s.classification, c)) continue;
      TA_RETURN_IF_ERROR(writeSubmapClass(*w.db, s.id, c));
      TA_ASSIGN_OR_RETURN(
          Query st, w.db->prepare("UPDATE submaps SET version = version + 1, updated_at_ms = ? "
                                  "WHERE id = ?"));
      st->bind(1, now).bind(2, s.id.value);
      TA_RETURN_IF_ERROR(st->run());
      ++report.changed;
    }
    TA_RETURN_IF_ERROR(tx.commit());
    report.submaps += batch.size();
    after = batch.back().id.value;
    if (progress) progress(report.submaps, std::max(total, report.submaps));
  }
  return report;
}

Result<ClassMapAnswer> Atlas::classMap(const ClassMapQuery& query) {
  if (!query.region.box) return Error::invalid("bbox", "required: minx,miny,maxx,maxy (W, metres)");
  std::shared_ptr<const ActiveModel> model;
  {
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    TA_ASSIGN_OR_RETURN(model, activeModelIn(*impl_, r.db()));
  }
  const bool by_cells = model && model->model.has_cells;
  terrain::CellGridParams grid_params =
      by_cells ? model->model.cell_grid : terrain::CellGridParams{};
  if (query.cell_m) grid_params.cell_m = *query.cell_m;
  if (auto st = terrain::validateCellGridParams(grid_params, "cells"); !st.ok()) {
    return Error::invalid("cell_m", "must be within [0.25, 20] m");
  }
  const Box3& box = *query.region.box;
  if (!box.min_m.head<2>().allFinite() || !box.max_m.head<2>().allFinite()) {
    return Error::invalid("bbox", "has a non-finite x or y bound");
  }
  if (box.empty()) return Error::invalid("bbox", "min is greater than max");
  const double cell = grid_params.cell_m;
  const double cols = std::ceil(box.max_m.x() / cell) - std::floor(box.min_m.x() / cell);
  const double rows = std::ceil(box.max_m.y() / cell) - std::floor(box.min_m.y() / cell);
  if (std::max(cols, 1.0) * std::max(rows, 1.0) > static_cast<double>(query.max_cells)) {
    return Error::invalid("bbox", "the region holds more than " + std::to_string(query.max_cells) +
                                      " cells of " + std::to_string(cell) +
                                      " m; ask for a smaller one or larger cells");
  }
  const terrain::GroundGrid grid = terrain::GroundGrid::covering(
      box.min_m.x(), box.min_m.y(), box.max_m.x(), box.max_m.y(), cell);
  const std::int64_t col0 = static_cast<std::int64_t>(std::llround(grid.x0_m / cell));
  const std::int64_t row0 = static_cast<std::int64_t>(std::llround(grid.y0_m / cell));

  ClassMapAnswer answer;
  answer.model_version = model ? model->version : 0;
  terrain::ClassMapBuilder builder =
      by_cells ? terrain::ClassMapBuilder(grid, model->model) : terrain::ClassMapBuilder(grid);
  RegionQuery region = query.region;
  region.limit = std::min<std::size_t>(kMaxRegionLimit, 1000);
  region.after.reset();
  while (true) {
    TA_ASSIGN_OR_RETURN(const SubmapPage page, querySubmaps(region));
    for (const SubmapRecord& s : page.submaps) {
      if (++answer.submaps > query.max_submaps) {
        return Error::invalid("bbox", "more than " + std::to_string(query.max_submaps) +
                                          " submaps meet this region; ask for a smaller one");
      }
      const Impl::CellsKey key{s.id.value, s.version, cell, grid_params.min_coverage,
                               grid_params.neighbourhood_m};
      std::shared_ptr<const std::vector<Impl::GlobalCell>> cells;
      {
        std::lock_guard lock(impl_->cells_mu);
        auto& lru = impl_->cells_lru;
        const auto it =
            std::find_if(lru.begin(), lru.end(), [&](const auto& e) { return e.first == key; });
        if (it != lru.end()) {
          lru.splice(lru.begin(), lru, it);
          cells = it->second;
        }
      }
      if (!cells) {
        TA_ASSIGN_OR_RETURN(const Mesh mesh, submapMesh(s.id));
        // The submap's own grid, aligned like every query's, so its measures
        // (the rise looks at its neighbours) do not depend on the query box.
        const terrain::GroundGrid own = terrain::GroundGrid::covering(
            s.box_w.min_m.x(), s.box_w.min_m.y(), s.box_w.max_m.x(), s.box_w.max_m.y(), cell);
        const auto own_col0 = static_cast<std::int64_t>(std::llround(own.x0_m / cell));
        const auto own_row0 = static_cast<std::int64_t>(std::llround(own.y0_m / cell));
        auto measured = std::make_shared<std::vector<Impl::GlobalCell>>();
        for (const terrain::CellObservation& o :
             terrain::measureCells(own, mesh, s.T_WS, grid_params)) {
          measured->push_back({own_col0 + static_cast<std::int64_t>(o.index % own.cols),
                               own_row0 + static_cast<std::int64_t>(o.index / own.cols), o.features,
                               o.centre_edge_m});
        }
        cells = measured;
        std::lock_guard lock(impl_->cells_mu);
        impl_->cells_lru.emplace_front(key, cells);
        if (impl_->cells_lru.size() > kCellsCacheEntries) impl_->cells_lru.pop_back();
      }
      std::vector<terrain::CellObservation> in_grid;
      for (const Impl::GlobalCell& g : *cells) {
        const std::int64_t c = g.col - col0, r = g.row - row0;
        if (c < 0 || r < 0 || c >= static_cast<std::int64_t>(grid.cols) ||
            r >= static_cast<std::int64_t>(grid.rows)) {
          continue;
        }
        in_grid.push_back({static_cast<std::size_t>(r) * grid.cols + static_cast<std::size_t>(c),
                           g.features, g.centre_edge_m});
      }
      const std::int8_t own_class = s.classification
                                        ? static_cast<std::int8_t>(s.classification->terrain_class)
                                        : terrain::kUnclassifiedCell;
      builder.addObservations(in_grid, s.captured_at_ms, s.id.value, own_class);
    }
    if (!page.next_after) break;
    region.after = page.next_after;
  }
  answer.map = builder.finish();
  return answer;
}

}  // namespace ta::storage
