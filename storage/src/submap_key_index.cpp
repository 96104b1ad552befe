// Region queries from memory (submap_key_index.hpp).
#include "submap_key_index.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "ta/core/scan.hpp"

namespace ta::storage {
namespace {

// An entry meeting more cells than this (a submap hundreds of cells wide) is
// tried by every query instead of filling the grid.
constexpr std::size_t kMaxCellsAnEntry = 64;
// At most this many cells a side, whatever the atlas's spread.
constexpr double kMaxCellsASide = 4096;

}  // namespace

Result<SubmapKeyIndex> SubmapKeyIndex::read(Database& db) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT id, version, updated_at_ms, captured_at_ms,"
                                           " min_x_m, min_y_m, min_z_m, max_x_m, max_y_m, max_z_m,"
                                           " class, rover_id FROM submaps ORDER BY id"));
  SubmapKeyIndex index;
  std::unordered_map<std::string, std::uint32_t> rover_of;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) -> Status {
    Entry e;
    e.key = {SubmapId{row.columnInt(0)}, row.columnInt(1), row.columnInt(2)};
    e.captured_at_ms = row.columnInt(3);
    for (int k = 0; k < 3; ++k) {
      e.min[k] = row.columnDouble(4 + k);
      e.max[k] = row.columnDouble(7 + k);
    }
    if (!row.columnIsNull(10)) {
      TA_ASSIGN_OR_RETURN(
          const TerrainClass c,
          parseTerrainClass(row.columnText(10), "submap " + std::to_string(e.key.id.value)));
      e.terrain_class = static_cast<std::uint8_t>(c);
    }
    auto [it, added] = rover_of.try_emplace(row.columnText(11), index.rovers_.size());
    if (added) index.rovers_.push_back(it->first);
    e.rover = it->second;
    index.entries_.push_back(e);
    return {};
  }));
  index.buildGrid();
  return index;
}

void SubmapKeyIndex::buildGrid() {
  if (entries_.empty()) return;
  double lo[2] = {entries_[0].min[0], entries_[0].min[1]};
  double hi[2] = {entries_[0].max[0], entries_[0].max[1]};
  std::vector<double> extents;
  extents.reserve(entries_.size());
  for (const Entry& e : entries_) {
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], e.min[k]);
      hi[k] = std::max(hi[k], e.max[k]);
    }
    extents.push_back(std::max(e.max[0] - e.min[0], e.max[1] - e.min[1]));
  }
  // About one entry a cell where they spread out, and cells no smaller than
  // a typical entry, so that most entries meet at most four.
  std::nth_element(extents.begin(), extents.begin() + extents.size() / 2, extents.end());
  const double w = hi[0] - lo[0], h = hi[1] - lo[1];
  cell_ = std::max({std::sqrt(w * h / static_cast<double>(entries_.size())),
                    extents[extents.size() / 2], w / kMaxCellsASide, h / kMaxCellsASide, 1e-3});
  x0_ = lo[0];
  y0_ = lo[1];
  cols_ = static_cast<std::size_t>(std::min(std::floor(w / cell_), kMaxCellsASide - 1)) + 1;
  rows_ = static_cast<std::size_t>(std::min(std::floor(h / cell_), kMaxCellsASide - 1)) + 1;

  // Two passes: count each cell's entries, then fill them in id order.
  cell_start_.assign(cols_ * rows_ + 1, 0);
  std::vector<bool> wide(entries_.size(), false);
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const auto [c0, c1, r0, r1] = cellsOf(entries_[i].min, entries_[i].max);
    if (Cells{c0, c1, r0, r1}.count() > kMaxCellsAnEntry) {
      wide[i] = true;
      wide_.push_back(static_cast<std::uint32_t>(i));
      continue;
    }
    for (std::size_t r = r0; r <= r1; ++r)
      for (std::size_t c = c0; c <= c1; ++c) ++cell_start_[r * cols_ + c + 1];
  }
  for (std::size_t k = 1; k < cell_start_.size(); ++k) cell_start_[k] += cell_start_[k - 1];
  cell_entries_.resize(cell_start_.back());
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (wide[i]) continue;
    const auto [c0, c1, r0, r1] = cellsOf(entries_[i].min, entries_[i].max);
    for (std::size_t r = r0; r <= r1; ++r)
      for (std::size_t c = c0; c <= c1; ++c)
        cell_entries_[fill[r * cols_ + c]++] = static_cast<std::uint32_t>(i);
  }
}

SubmapKeyIndex::Cells SubmapKeyIndex::cellsOf(const double* min, const double* max) const {
  const auto at = [&](double v, double origin, std::size_t n) {
    const double i = std::floor((v - origin) / cell_);
    return i <= 0 ? std::size_t{0}
                  : std::min(static_cast<std::size_t>(std::min(i, kMaxCellsASide)), n - 1);
  };
  return {at(min[0], x0_, cols_), at(max[0], x0_, cols_), at(min[1], y0_, rows_),
          at(max[1], y0_, rows_)};
}

// The region statement's tests, in its terms: the exact double columns
// against the box (its z range by regionZRange), then the filters.
bool SubmapKeyIndex::passes(const Entry& e, const RegionQuery& q,
                            std::optional<std::uint32_t> rover) const {
  if (q.box) {
    const Box3& b = *q.box;
    for (int k = 0; k < 2; ++k) {
      if (!(e.max[k] >= b.min_m[k] && e.min[k] <= b.max_m[k])) return false;
    }
    if (const auto z = regionZRange(b); z && !(e.max[2] >= z->first && e.min[2] <= z->second))
      return false;
  }
  if (q.terrain_class && e.terrain_class != static_cast<std::uint8_t>(*q.terrain_class))
    return false;
  if (rover && e.rover != *rover) return false;
  if (q.captured_from_ms && e.captured_at_ms < *q.captured_from_ms) return false;
  if (q.captured_to_ms && e.captured_at_ms >= *q.captured_to_ms) return false;
  return true;
}

SubmapKeyPage SubmapKeyIndex::query(const RegionQuery& q) const {
  SubmapKeyPage page;
  std::optional<std::uint32_t> rover;
  if (q.rover_id) {
    const auto it = std::find(rovers_.begin(), rovers_.end(), *q.rover_id);
    if (it == rovers_.end()) return page;
    rover = static_cast<std::uint32_t>(it - rovers_.begin());
  }
  // Entries after the cursor: ids ascend with the index.
  const std::int64_t after = q.after ? q.after->value : 0;
  const auto first = static_cast<std::size_t>(
      std::partition_point(entries_.begin(), entries_.end(),
                           [&](const Entry& e) { return e.key.id.value <= after; }) -
      entries_.begin());
  // Takes entry i if it passes; false once the page and one more are found.
  const auto take = [&](std::size_t i) {
    if (!passes(entries_[i], q, rover)) return true;
    if (page.submaps.size() == q.limit) {
      page.next_after = page.submaps.back().id;
      return false;
    }
    page.submaps.push_back(entries_[i].key);
    return true;
  };

  Cells cells;
  bool by_cells = q.box.has_value() && cols_ > 0;
  if (by_cells) {
    const double min[2] = {q.box->min_m.x(), q.box->min_m.y()};
    const double max[2] = {q.box->max_m.x(), q.box->max_m.y()};
    cells = cellsOf(min, max);
    // A box over much of the atlas reads the entries in order instead: the
    // walk stops at the page's end.
    by_cells = cells.count() * 4 <= cols_ * rows_;
  }
  const auto [c0, c1, r0, r1] = cells;
  if (!by_cells) {
    for (std::size_t i = first; i < entries_.size(); ++i)
      if (!take(i)) break;
    return page;
  }
  std::vector<std::uint32_t> candidates(wide_.begin(), wide_.end());
  for (std::size_t r = r0; r <= r1; ++r) {
    const std::uint32_t* begin = cell_entries_.data() + cell_start_[r * cols_ + c0];
    const std::uint32_t* end = cell_entries_.data() + cell_start_[r * cols_ + c1 + 1];
    // Row r's cells c0..c1 are contiguous in cell_entries_.
    for (const std::uint32_t* p = begin; p != end; ++p)
      if (*p >= first) candidates.push_back(*p);
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  for (const std::uint32_t i : candidates) {
    if (i < first) continue;
    if (!take(i)) break;
  }
  return page;
}

Result<std::shared_ptr<const SubmapKeyIndex>> SubmapKeyIndexCache::current() {
  std::unique_lock lock(mu_);
  if (reading_) return std::shared_ptr<const SubmapKeyIndex>();
  if (!watch_) {
    TA_ASSIGN_OR_RETURN(watch_, Database::open(path_, Database::Mode::kReadOnly));
  }
  std::int64_t data_version = 0;
  {
    TA_ASSIGN_OR_RETURN(Query st, watch_->prepare("PRAGMA data_version"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) return Error::internal("atlas", "PRAGMA data_version gave no row");
    data_version = st->columnInt(0);
  }
  if (index_ && data_version == index_data_version_) return index_;
  // Some connection committed: the scan queue, a token, or a submap.
  std::optional<std::int64_t> changes;
  {
    TA_ASSIGN_OR_RETURN(Query st, watch_->prepare("SELECT n FROM submap_changes"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (row) changes = st->columnInt(0);
  }
  if (index_ && changes && changes == index_changes_) {
    index_data_version_ = data_version;
    return index_;
  }
  const Clock::time_point start = Clock::now();
  if (start < next_read_) return std::shared_ptr<const SubmapKeyIndex>();
  // Read outside the lock: the queries meanwhile ask the database.
  reading_ = true;
  std::unique_ptr<Database> db = std::move(watch_);
  lock.unlock();
  Result<SubmapKeyIndex> read = SubmapKeyIndex::read(*db);
  ++reads_;
  lock.lock();
  watch_ = std::move(db);
  reading_ = false;
  next_read_ = Clock::now() + 4 * (Clock::now() - start);
  if (!read.ok()) return read.error();
  // Read after data_version and the count were: what it holds is at least
  // that new.
  index_ = std::make_shared<const SubmapKeyIndex>(std::move(read).value());
  index_data_version_ = data_version;
  index_changes_ = changes;
  return index_;
}

}  // namespace ta::storage
