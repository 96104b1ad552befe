// Stored height grids (heights.hpp, schema/0012).
#include "heights.hpp"

#include <zstd.h>

#include <cstring>
#include <vector>

#include "atlas_impl.hpp"
#include "draco_codec.hpp"
#include "hash.hpp"

namespace ta::storage {
namespace {

// Submaps filled per transaction at open: each is decoded and rasterized.
constexpr std::int64_t kFillBatch = 64;
// Fast: the grid is written at every ingest. Byte planes leave zstd the
// runs of NaN and +inf of unseen cells and the shared exponents of heights.
constexpr int kZstdLevel = 1;

std::string where(SubmapId id) {
  return "submap " + std::to_string(id.value) + " heights";
}

// The grid's three arrays in their stored order.
const std::vector<float>* arraysOf(const traverse::HeightGrid& g, int k) {
  return k == 0 ? &g.floor_z_m : k == 1 ? &g.ceiling_z_m : &g.centre_edge_m;
}
std::vector<float>* arraysOf(traverse::HeightGrid& g, int k) {
  return k == 0 ? &g.floor_z_m : k == 1 ? &g.ceiling_z_m : &g.centre_edge_m;
}

}  // namespace

Result<PackedHeights> packedHeightsOf(const Mesh& decoded_s, const Pose& T_WS) {
  TA_ASSIGN_OR_RETURN(const traverse::HeightGrid grid, traverse::rasterizeHeights(decoded_s, T_WS));
  const std::size_t n = grid.window.cellCount();
  std::string planes(3 * 4 * n, '\0');
  char* out = planes.data();
  for (int k = 0; k < 3; ++k) {
    const auto* in = reinterpret_cast<const unsigned char*>(arraysOf(grid, k)->data());
    for (std::size_t b = 0; b < 4; ++b)
      for (std::size_t i = 0; i < n; ++i) *out++ = static_cast<char>(in[i * 4 + b]);
  }
  PackedHeights p;
  p.window = grid.window;
  p.seen_cells = grid.seenCount();
  p.zstd.resize(ZSTD_compressBound(planes.size()));
  const std::size_t size =
      ZSTD_compress(p.zstd.data(), p.zstd.size(), planes.data(), planes.size(), kZstdLevel);
  if (ZSTD_isError(size)) return Error::internal("zstd", ZSTD_getErrorName(size));
  p.zstd.resize(size);
  return p;
}

Status writeHeights(Database& db, SubmapId id, const PackedHeights& p) {
  const Sha256Digest checksum = sha256(p.zstd);
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("INSERT INTO submap_heights (submap_id, "
                                           "cell_m, col0, row0, cols, rows, seen_cells, "
                                           "heights_zstd, heights_sha256) VALUES (?, ?, ?, ?, ?, "
                                           "?, ?, ?, ?) ON CONFLICT (submap_id) DO UPDATE SET "
                                           "cell_m = excluded.cell_m, col0 = excluded.col0, "
                                           "row0 = excluded.row0, cols = excluded.cols, "
                                           "rows = excluded.rows, seen_cells = "
                                           "excluded.seen_cells, heights_zstd = "
                                           "excluded.heights_zstd, heights_sha256 = "
                                           "excluded.heights_sha256"));
  st->bind(1, id.value)
      .bind(2, p.window.cell_m)
      .bind(3, p.window.col0)
      .bind(4, p.window.row0)
      .bind(5, p.window.cols)
      .bind(6, p.window.rows)
      .bind(7, static_cast<std::int64_t>(p.seen_cells))
      .bindBlob(8, p.zstd)
      .bindBlob(9, digestView(checksum));
  return st->run();
}

Result<std::optional<PackedHeights>> heightsOrNone(const Mesh& decoded_s, const Pose& T_WS) {
  auto packed = packedHeightsOf(decoded_s, T_WS);
  if (packed.ok()) return std::optional<PackedHeights>(std::move(packed).value());
  if (packed.error().code == ErrorCode::kTooLarge) return std::optional<PackedHeights>();
  return std::move(packed).takeError();
}

Status replaceHeights(Database& db, SubmapId id, const std::optional<PackedHeights>& packed) {
  if (packed) return writeHeights(db, id, *packed);
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("DELETE FROM submap_heights WHERE submap_id = ?"));
  st->bind(1, id.value);
  return st->run();
}

Result<std::optional<StoredHeights>> readHeights(Database& db, SubmapId id) {
  TA_ASSIGN_OR_RETURN(
      Query st, db.prepare("SELECT h.cell_m, h.col0, h.row0, h.cols, h.rows, h.seen_cells, "
                           "h.heights_zstd, h.heights_sha256, s.version FROM submap_heights h "
                           "JOIN submaps s ON s.id = h.submap_id WHERE h.submap_id = ?"));
  st->bind(1, id.value);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<StoredHeights>();
  StoredHeights out;
  traverse::GridWindow& w = out.grid.window;
  w.cell_m = st->columnDouble(0);
  w.col0 = st->columnInt(1);
  w.row0 = st->columnInt(2);
  w.cols = st->columnInt(3);
  w.rows = st->columnInt(4);
  const auto seen = static_cast<std::size_t>(st->columnInt(5));
  const std::string_view blob = st->columnBlob(6);
  if (digestView(sha256(blob)) != st->columnBlob(7))
    return Error::corrupt(where(id), "the height grid fails its checksum");
  out.submap_version = st->columnInt(8);
  if (!(w.cols >= 0 && w.rows >= 0 &&
        static_cast<double>(w.cols) * static_cast<double>(w.rows) <=
            static_cast<double>(traverse::kMaxHeightGridCells)))
    return Error::corrupt(where(id), "the height grid's window is out of range");
  const std::size_t n = w.cellCount();
  const unsigned long long size = ZSTD_getFrameContentSize(blob.data(), blob.size());
  if (size != 12ull * n)
    return Error::corrupt(where(id), "the height grid holds " + std::to_string(size) +
                                         " bytes, not those of its window");
  std::string planes(size, '\0');
  const std::size_t got = ZSTD_decompress(planes.data(), planes.size(), blob.data(), blob.size());
  if (ZSTD_isError(got) || got != size)
    return Error::corrupt(where(id), "the height grid does not decompress");
  const char* in = planes.data();
  for (int k = 0; k < 3; ++k) {
    std::vector<float>& values = *arraysOf(out.grid, k);
    values.resize(n);
    auto* bytes = reinterpret_cast<unsigned char*>(values.data());
    for (std::size_t b = 0; b < 4; ++b)
      for (std::size_t i = 0; i < n; ++i) bytes[i * 4 + b] = static_cast<unsigned char>(*in++);
  }
  if (out.grid.seenCount() != seen)
    return Error::corrupt(where(id), "the height grid's seen cells are not the row's");
  return std::optional<StoredHeights>(std::move(out));
}

bool sameHeights(const traverse::HeightGrid& a, const traverse::HeightGrid& b) {
  const auto& wa = a.window;
  const auto& wb = b.window;
  if (wa.cell_m != wb.cell_m || wa.col0 != wb.col0 || wa.row0 != wb.row0 || wa.cols != wb.cols ||
      wa.rows != wb.rows)
    return false;
  for (int k = 0; k < 3; ++k) {
    const auto& x = *arraysOf(a, k);
    const auto& y = *arraysOf(b, k);
    if (x.size() != y.size() || std::memcmp(x.data(), y.data(), x.size() * sizeof(float)) != 0)
      return false;
  }
  return true;
}

Status fillHeights(Database& db) {
  std::int64_t after = 0;
  while (true) {
    Transaction tx(db, Transaction::kImmediate);
    TA_RETURN_IF_ERROR(tx.begun());
    std::vector<std::int64_t> ids;
    {
      TA_ASSIGN_OR_RETURN(
          Query st, db.prepare("SELECT s.id FROM submaps s WHERE s.id > ? AND NOT EXISTS (SELECT "
                               "1 FROM submap_heights h WHERE h.submap_id = s.id) ORDER BY s.id "
                               "LIMIT ?"));
      st->bind(1, after).bind(2, kFillBatch);
      TA_ASSIGN_OR_RETURN(
          ids, collectRows<std::int64_t>(st, [](Statement& row) { return row.columnInt(0); }));
    }
    if (ids.empty()) return tx.commit();
    for (const std::int64_t raw : ids) {
      const SubmapId id{raw};
      // A row or mesh that fails its checksum keeps no grid: `atlas check`
      // names it, and opening the atlas must not fail on it.
      auto record = loadSubmap(db, id);
      if (!record.ok() && record.error().code != ErrorCode::kCorrupt)
        return std::move(record).takeError();
      if (!record.ok()) continue;
      auto blob = loadVerifiedBlob(db, id);
      if (!blob.ok() && blob.error().code != ErrorCode::kCorrupt)
        return std::move(blob).takeError();
      if (!blob.ok()) continue;
      auto mesh = decodeDraco(*blob, "submap " + std::to_string(raw));
      if (!mesh.ok()) continue;
      auto packed = packedHeightsOf(*mesh, record->T_WS);
      if (!packed.ok() && packed.error().code == ErrorCode::kInternal)
        return std::move(packed).takeError();
      if (!packed.ok()) continue;
      TA_RETURN_IF_ERROR(writeHeights(db, id, *packed));
    }
    TA_RETURN_IF_ERROR(tx.commit());
    after = ids.back();
  }
}

}  // namespace ta::storage
