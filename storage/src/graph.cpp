// The atlas graph (schema/0003_submaps.sql, graph_edges).
#include <cstring>

#include "atlas_impl.hpp"
#include "ta/core/bounds.hpp"

namespace ta::storage {
namespace {

// The last is 1 when the covariance matches its checksum (schema/0008).
constexpr const char* kEdgeColumns =
    "id, from_submap, to_submap, tx_m, ty_m, tz_m, qw, qx, qy, qz, covariance, source, "
    "created_at_ms, covariance_sha256 IS NOT NULL AND covariance_sha256 = "
    "ta_sha256_fields(covariance)";

// kCorrupt ("edge N") for a covariance that fails its checksum.
Result<GraphEdge> edgeFromRow(Statement& st) {
  GraphEdge e;
  e.id = st.columnInt(0);
  if (st.columnInt(13) != 1)
    return Error::corrupt("edge " + std::to_string(e.id), "covariance fails its checksum");
  e.from = SubmapId{st.columnInt(1)};
  e.to = SubmapId{st.columnInt(2)};
  e.T_from_to.translation_m = {st.columnDouble(3), st.columnDouble(4), st.columnDouble(5)};
  e.T_from_to.rotation = Eigen::Quaterniond(st.columnDouble(6), st.columnDouble(7),
                                            st.columnDouble(8), st.columnDouble(9));
  if (!st.columnIsNull(10)) {
    const auto v = unpackF64(st.columnBlob(10));
    if (v.size() == 36) {
      e.T_from_to.covariance =
          Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(v.data());
    }
  }
  e.source = st.columnText(11);
  e.created_at_ms = st.columnInt(12);
  return e;
}

}  // namespace

Result<std::int64_t> Atlas::addGraphEdge(const GraphEdge& edge) {
  TA_RETURN_IF_ERROR(checkStoredPose(edge.T_from_to, "edge.T_from_to", PoseKind::kRelative));
  if (edge.from == edge.to) return Error::invalid("edge.to", "an edge joins two different submaps");
  if (edge.source.empty() || edge.source.size() > 64) {
    return Error::invalid("edge.source", "must be 1 to 64 characters");
  }
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  for (const auto& [id, field] :
       {std::pair{edge.from, "edge.from"}, std::pair{edge.to, "edge.to"}}) {
    TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("SELECT 1 FROM submaps WHERE id = ?"));
    st->bind(1, id.value);
    TA_ASSIGN_OR_RETURN(const bool found, st->step());
    if (!found) return Error::notFound(field, "no submap " + std::to_string(id.value));
  }
  TA_ASSIGN_OR_RETURN(
      Query st,
      w.db->prepare(
          "INSERT INTO graph_edges (from_submap, to_submap, tx_m, ty_m, tz_m, qw, qx, qy, "
          "qz, covariance, source, created_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
          "RETURNING id"));
  const Pose& p = edge.T_from_to;
  st->bind(1, edge.from.value).bind(2, edge.to.value);
  st->bind(3, p.translation_m.x()).bind(4, p.translation_m.y()).bind(5, p.translation_m.z());
  st->bind(6, p.rotation.w())
      .bind(7, p.rotation.x())
      .bind(8, p.rotation.y())
      .bind(9, p.rotation.z());
  if (p.covariance) {
    const Eigen::Matrix<double, 6, 6, Eigen::RowMajor> rm = *p.covariance;
    st->bindBlob(10, packF64(rm.data(), 36));
  } else {
    st->bindNull(10);
  }
  st->bind(11, edge.source).bind(12, edge.created_at_ms ? edge.created_at_ms : nowMs());
  TA_ASSIGN_OR_RETURN(const std::int64_t id, insertedId(st));
  TA_RETURN_IF_ERROR(tx.commit());
  return id;
}

Result<std::vector<GraphEdge>> Atlas::graphEdges(std::optional<SubmapId> submap) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st,
                      r.db().prepare(std::string("SELECT ") + kEdgeColumns +
                                     " FROM graph_edges WHERE CAST(?1 AS BIGINT) IS NULL OR "
                                     "from_submap = ?1 OR to_submap = ?1 ORDER BY id"));
  st->bindOptional(1, submap ? std::optional<std::int64_t>(submap->value) : std::nullopt);
  return collectRows<GraphEdge>(st, edgeFromRow);
}

Status Atlas::deleteGraphEdge(std::int64_t id) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("DELETE FROM graph_edges WHERE id = ?"));
  st->bind(1, id);
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0) return Error::notFound("edge_id", "no edge " + std::to_string(id));
  return tx.commit();
}

}  // namespace ta::storage
