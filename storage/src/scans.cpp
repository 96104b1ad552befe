// The durable ingest queue (schema/0002_scans.sql).
#include <openssl/err.h>
#include <openssl/rand.h>

#include <algorithm>
#include <cstring>

#include "atlas_impl.hpp"
#include "hash.hpp"
#include "raw_points.hpp"
#include "ta/formats/sidecar.hpp"

namespace ta::storage {
namespace {

// Past this a scan is refused: 16M points is 8x the largest scan the server
// accepts and keeps one queue row under SQLite's 1 GB blob limit.
constexpr std::size_t kMaxScanPoints = std::size_t{16} << 20;

constexpr const char* kScanColumns =
    "scan_id, rover_id, captured_at_ms, received_at_ms, updated_at_ms, point_count, "
    "EXISTS (SELECT 1 FROM scan_points p WHERE p.scan_row = scans.id), payload_sha256, status, "
    "error, attempts, "
    "(SELECT id FROM submaps WHERE submaps.scan_row = scans.id)";

Result<ScanStatus> parseStatus(const std::string& s) {
  if (s == "queued") return ScanStatus::kQueued;
  if (s == "processing") return ScanStatus::kProcessing;
  if (s == "done") return ScanStatus::kDone;
  if (s == "failed") return ScanStatus::kFailed;
  return Error::corrupt("scans.status", "unknown status '" + s + "'");
}

ScanRecord scanFromRow(Statement& st) {
  ScanRecord r;
  r.scan_id = scanIdFromBlob(st.columnBlob(0));
  r.rover_id = st.columnText(1);
  r.captured_at_ms = st.columnInt(2);
  r.received_at_ms = st.columnInt(3);
  r.updated_at_ms = st.columnInt(4);
  r.point_count = static_cast<std::size_t>(st.columnInt(5));
  r.points_kept = st.columnInt(6) != 0;
  const auto digest = st.columnBlob(7);
  std::memcpy(r.payload_sha256.data(), digest.data(),
              std::min(digest.size(), r.payload_sha256.size()));
  // The schema's CHECK admits only the four names.
  auto status = parseStatus(st.columnText(8));
  r.status = status.ok() ? *status : ScanStatus::kFailed;
  r.error = st.columnText(9);
  r.attempts = static_cast<int>(st.columnInt(10));
  if (!st.columnIsNull(11)) r.submap = SubmapId{st.columnInt(11)};
  return r;
}

Result<ScanRecord> findScan(Database& db, const ScanId& id) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare(std::string("SELECT ") + kScanColumns +
                                           " FROM scans WHERE scan_id = ?"));
  st->bindBlob(1, scanIdBlob(id));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::notFound("scan_id", "no scan " + id.str());
  return scanFromRow(*st);
}

bool validRoverId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
           c == '_' || c == '-';
  });
}

Status validateScan(const Scan& scan) {
  if (scan.meta.scan_id.isNil()) return Error::invalid("scan_id", "must not be the nil UUID");
  if (!validRoverId(scan.meta.rover_id)) {
    return Error::invalid("rover_id", "must be 1-64 characters of A-Z a-z 0-9 . _ -");
  }
  TA_RETURN_IF_ERROR(validatePose(scan.meta.T_WS, "pose"));
  TA_RETURN_IF_ERROR(validateSensorInfo(scan.meta.sensor, "sensor"));
  if (scan.cloud.size() == 0) return Error::invalid("points", "the scan has no points");
  if (scan.cloud.size() > kMaxScanPoints) {
    return Error::tooLarge("points", std::to_string(scan.cloud.size()) + " points; at most " +
                                         std::to_string(kMaxScanPoints));
  }
  if (scan.cloud.hasIntensity() && scan.cloud.intensity.size() != scan.cloud.size()) {
    return Error::invalid("points.intensity", "one intensity per point is required");
  }
  if (scan.cloud.hasColour()) {
    if (scan.cloud.colour.size() != scan.cloud.size())
      return Error::invalid("points.colour", "one colour per point is required");
    if (!validColourBits(scan.cloud.colour_bits))
      return Error::invalid(
          "points.colour",
          "colour depth " + std::to_string(scan.cloud.colour_bits) + " bits; 8 or 16 are kept");
    const unsigned top = (1u << scan.cloud.colour_bits) - 1;
    for (std::size_t i = 0; i < scan.cloud.colour.size(); ++i) {
      for (const std::uint16_t c : scan.cloud.colour[i]) {
        if (c > top)
          return Error::invalid("points.colour", "point " + std::to_string(i) + "'s channel " +
                                                     std::to_string(c) + " is over " +
                                                     std::to_string(top));
      }
    }
  }
  return {};
}

// Reads, decompresses and verifies a stored raw scan.
Result<Scan> decodeStoredScan(const ScanId& id, const std::string& sidecar, std::string_view frame,
                              std::string_view digest) {
  const std::string where = "scan " + id.str();
  TA_ASSIGN_OR_RETURN(std::string packed, decompressPoints(frame, std::size_t{1} << 30, where));
  const Sha256Digest actual = payloadDigestOf(sidecar, packed);
  if (digest != digestView(actual))
    return Error::corrupt(where, "raw scan does not match its payload hash");
  TA_ASSIGN_OR_RETURN(PointCloud cloud, unpackPoints(packed, where));
  auto meta = formats::parseSidecar(sidecar);
  if (!meta.ok()) return Error::corrupt(where, "stored sidecar: " + meta.error().message());
  return Scan{std::move(meta).value(), std::move(cloud)};
}

// Drops from the atlas's unreleased claims those a committed claim gave back.
void forgetReleased(Atlas::Impl& impl, const std::vector<Atlas::Impl::Unreleased>& released) {
  if (released.empty()) return;
  std::lock_guard lock(impl.unreleased_mu);
  auto& v = impl.unreleased;
  v.erase(std::remove_if(v.begin(), v.end(),
                         [&](const Atlas::Impl::Unreleased& u) {
                           return std::find(released.begin(), released.end(), u) != released.end();
                         }),
          v.end());
}

std::string_view tokenView(const ClaimToken& token) {
  return {reinterpret_cast<const char*>(token.bytes.data()), token.bytes.size()};
}

Result<ClaimToken> newClaimToken() {
  ClaimToken token;
  if (RAND_bytes(token.bytes.data(), static_cast<int>(token.bytes.size())) != 1) {
    return Error::internal("claim_token", "OpenSSL could not produce random bytes (error " +
                                              std::to_string(ERR_get_error()) + ")");
  }
  return token;
}

Error leaseLost(const ScanId& id) {
  return Error::conflict("lease", "the claim of scan " + id.str() +
                                      " no longer holds: its lease ended and another claim took "
                                      "it, or it was given back or failed; nothing was changed");
}

// The claimable scans: queued, or processing under a lease that ended (?1 is
// now) or under none (a claim from before schema 0013). Each arm walks
// scans_by_status (status, id) and stops at its first row.
constexpr const char* kOldestClaimable =
    "SELECT min(id) FROM ("
    "SELECT id FROM (SELECT id FROM scans WHERE status = 'queued' ORDER BY id LIMIT 1) q "
    "UNION ALL SELECT id FROM (SELECT id FROM scans WHERE status = 'processing' AND "
    "(lease_expires_at_ms IS NULL OR lease_expires_at_ms <= ?1) ORDER BY id LIMIT 1) p) c";

// PostgreSQL's claim: the oldest claimable row no other claimant has locked
// (several workers on several hosts each take a different one, none waits).
constexpr const char* kClaimablePg =
    "SELECT id FROM scans WHERE status = 'queued' OR (status = 'processing' AND "
    "(lease_expires_at_ms IS NULL OR lease_expires_at_ms <= ?1)) ORDER BY id LIMIT 1 "
    "FOR UPDATE SKIP LOCKED";

// The advisory lock that stands for ATLAS.claims on PostgreSQL: every atlas
// that claims holds it shared (on its writer connection, for as long as it is
// open); recoverInterrupted takes it exclusive on a connection of its own to
// learn that no claimant is alive. Its bytes spell "taClaims".
constexpr const char* kClaimsLockKey = "8386105405722044787";

// The time leases are measured in: on PostgreSQL the database's clock, which
// every host shares (a host's clock may be off by more than a lease); on
// SQLite, one host's, this process's.
Result<std::int64_t> leaseClockMs(Database& db) {
  if (db.dialect() == Dialect::kSqlite) return nowMs();
  TA_ASSIGN_OR_RETURN(
      Query st, db.prepare("SELECT CAST(floor(extract(epoch FROM clock_timestamp()) * 1000) AS "
                           "bigint)"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::internal("postgresql", "clock_timestamp() returned no row");
  return st->columnInt(0);
}

// Fails (at ?1, now) the processing scans claimed ?2 times whose lease ended
// by ?3.
constexpr const char* kGiveUpExpired =
    "UPDATE scans SET status = 'failed', updated_at_ms = ?1, "
    "error = 'gave up after ' || attempts || ' attempts', claim_token = NULL, "
    "lease_expires_at_ms = NULL WHERE status = 'processing' AND attempts >= ?2 AND "
    "(lease_expires_at_ms IS NULL OR lease_expires_at_ms <= ?3)";

Status validLease(std::int64_t lease_ms) {
  if (lease_ms < kMinLeaseMs || lease_ms > kMaxLeaseMs) {
    return Error::invalid("lease_ms", std::to_string(lease_ms) + " ms; must be within " +
                                          std::to_string(kMinLeaseMs) + ".." +
                                          std::to_string(kMaxLeaseMs));
  }
  return {};
}

// This atlas's shared lock on ATLAS.claims, taken once before its first
// claim (recoverInterrupted), kept while it is open.
Status holdClaims(Atlas::Impl& impl) {
  if (impl.memory) return {};
  std::lock_guard lock(impl.claims_mu);
  if (impl.dialect == Dialect::kPostgres) {
    if (impl.claims_advisory) return {};
    TA_ASSIGN_OR_RETURN(auto w, impl.writerLock());
    TA_RETURN_IF_ERROR(w.db->exec(
        std::string("SELECT pg_advisory_lock_shared(") + kClaimsLockKey + ")", "claims"));
    impl.claims_advisory = true;
    return {};
  }
  if (impl.claims_held) return {};
  TA_ASSIGN_OR_RETURN(ClaimsFile held, ClaimsFile::share(impl.path));
  impl.claims_held.emplace(std::move(held));
  return {};
}

}  // namespace

const char* scanStatusName(ScanStatus status) {
  switch (status) {
    case ScanStatus::kQueued:
      return "queued";
    case ScanStatus::kProcessing:
      return "processing";
    case ScanStatus::kDone:
      return "done";
    case ScanStatus::kFailed:
      return "failed";
  }
  return "?";
}

std::string scanIdBlob(const ScanId& id) {
  return {reinterpret_cast<const char*>(id.bytes().data()), id.bytes().size()};
}

ScanId scanIdFromBlob(std::string_view bytes) {
  std::array<std::uint8_t, 16> b{};
  std::memcpy(b.data(), bytes.data(), std::min(bytes.size(), b.size()));
  return ScanId(b);
}

Sha256Digest Atlas::payloadDigest(const Scan& scan) {
  return payloadDigestOf(formats::writeSidecar(scan.meta), packPoints(scan.cloud));
}

Result<EnqueueOutcome> Atlas::enqueueScan(const Scan& scan, std::int64_t received_at_ms) {
  TA_RETURN_IF_ERROR(validateScan(scan));
  // Hashing and compression happen before the write lock is taken.
  const std::string sidecar = formats::writeSidecar(scan.meta);
  const std::string packed = packPoints(scan.cloud);
  const Sha256Digest digest = payloadDigestOf(sidecar, packed);
  TA_ASSIGN_OR_RETURN(const std::string frame, compressPoints(packed));

  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  auto existing = findScan(*w.db, scan.meta.scan_id);
  if (existing.ok()) {
    if (existing->payload_sha256 != digest) {
      return Error::conflict(
          "scan_id", "scan " + scan.meta.scan_id.str() + " was already pushed with other content");
    }
    return EnqueueOutcome{false, std::move(existing).value()};
  }
  if (existing.error().code != ErrorCode::kNotFound) return std::move(existing).takeError();
  std::int64_t scan_row = 0;
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare("INSERT INTO scans (scan_id, rover_id, captured_at_ms, received_at_ms, "
                      "sidecar, point_count, payload_sha256, status, attempts, "
                      "updated_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?, 'queued', 0, ?) RETURNING id"));
    st->bindBlob(1, scanIdBlob(scan.meta.scan_id)).bind(2, scan.meta.rover_id);
    st->bind(3, scan.meta.captured_at_ms).bind(4, received_at_ms).bind(5, sidecar);
    st->bind(6, static_cast<std::int64_t>(scan.cloud.size())).bindBlob(7, digestView(digest));
    st->bind(8, received_at_ms);
    TA_ASSIGN_OR_RETURN(scan_row, insertedId(st));
  }
  {
    TA_ASSIGN_OR_RETURN(Query st,
                        w.db->prepare("INSERT INTO scan_points (scan_row, points) VALUES (?, ?)"));
    st->bind(1, scan_row).bindBlob(2, frame);
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_ASSIGN_OR_RETURN(ScanRecord record, findScan(*w.db, scan.meta.scan_id));
  TA_RETURN_IF_ERROR(tx.commit());
  return EnqueueOutcome{true, std::move(record)};
}

Result<ScanRecord> Atlas::scanRecord(const ScanId& id) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return findScan(r.db(), id);
}

Result<Scan> Atlas::loadScan(const ScanId& id) {
  std::string sidecar, frame, digest;
  {
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    TA_ASSIGN_OR_RETURN(
        Query st,
        r.db().prepare("SELECT s.sidecar, p.points, s.payload_sha256 FROM scans s "
                       "LEFT JOIN scan_points p ON p.scan_row = s.id WHERE s.scan_id = ?"));
    st->bindBlob(1, scanIdBlob(id));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) return Error::notFound("scan_id", "no scan " + id.str());
    if (st->columnIsNull(1))
      return Error::notFound("scan_id", "the raw points of scan " + id.str() + " were dropped");
    sidecar = st->columnText(0);
    frame = std::string(st->columnBlob(1));
    digest = std::string(st->columnBlob(2));
  }
  return decodeStoredScan(id, sidecar, frame, digest);
}

Result<std::optional<ClaimedScan>> Atlas::claimNextScan(const ClaimParams& params) {
  TA_RETURN_IF_ERROR(validLease(params.lease_ms));
  if (params.max_attempts < 1) return Error::invalid("max_attempts", "must be at least 1");
  TA_RETURN_IF_ERROR(holdClaims(*impl_));
  std::vector<Impl::Unreleased> released;
  {
    std::lock_guard lock(impl_->unreleased_mu);
    released = impl_->unreleased;
  }
  if (released.empty()) {
    // An idle worker polls: a reader's look keeps it off the write lock.
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    TA_ASSIGN_OR_RETURN(const std::int64_t now, leaseClockMs(r.db()));
    TA_ASSIGN_OR_RETURN(Query st, r.db().prepare(kOldestClaimable));
    st->bind(1, now);
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row || st->columnIsNull(0)) return std::optional<ClaimedScan>();
  }
  TA_ASSIGN_OR_RETURN(const ClaimToken token, newClaimToken());
  ScanId id;
  std::string sidecar, frame, digest;
  int attempts = 0;
  RemeshParams remesh;
  {
    TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
    const bool pg = w.db->dialect() == Dialect::kPostgres;
    Transaction tx(*w.db, Transaction::kRowLocks);
    TA_RETURN_IF_ERROR(tx.begun());
    TA_ASSIGN_OR_RETURN(const std::int64_t now, leaseClockMs(*w.db));
    for (const Impl::Unreleased& unreleased : released) {
      TA_ASSIGN_OR_RETURN(
          Query st, w.db->prepare("UPDATE scans SET status = 'queued', claim_token = NULL, "
                                  "lease_expires_at_ms = NULL, updated_at_ms = ? WHERE scan_id = ? "
                                  "AND status = 'processing' AND claim_token = ?"));
      st->bind(1, now).bindBlob(2, scanIdBlob(unreleased.scan_id));
      st->bindBlob(3, tokenView(unreleased.token));
      TA_RETURN_IF_ERROR(st->run());
    }
    {
      TA_ASSIGN_OR_RETURN(Query st, w.db->prepare(kGiveUpExpired));
      st->bind(1, now).bind(2, std::int64_t{params.max_attempts}).bind(3, now);
      TA_RETURN_IF_ERROR(st->run());
    }
    std::int64_t row_id = 0;
    {
      TA_ASSIGN_OR_RETURN(Query oldest, w.db->prepare(pg ? kClaimablePg : kOldestClaimable));
      oldest->bind(1, now);
      TA_ASSIGN_OR_RETURN(const bool found, oldest->step());
      if (!found || oldest->columnIsNull(0)) {
        oldest->reset();
        TA_RETURN_IF_ERROR(tx.commit());
        forgetReleased(*impl_, released);
        return std::optional<ClaimedScan>();
      }
      row_id = oldest->columnInt(0);
    }
    {
      TA_ASSIGN_OR_RETURN(
          Query st,
          w.db->prepare(
              "SELECT s.scan_id, s.sidecar, p.points, s.payload_sha256, s.attempts, "
              "s.remesh_target_ratio, s.remesh_max_error_m, s.remesh_max_range_m "
              "FROM scans s LEFT JOIN scan_points p ON p.scan_row = s.id WHERE s.id = ?"));
      st->bind(1, row_id);
      TA_ASSIGN_OR_RETURN(const bool row, st->step());
      if (!row) return Error::internal("scans", "the claimable row vanished in its transaction");
      id = scanIdFromBlob(st->columnBlob(0));
      sidecar = st->columnText(1);
      frame = std::string(st->columnBlob(2));
      digest = std::string(st->columnBlob(3));
      attempts = static_cast<int>(st->columnInt(4)) + 1;
      auto optionalReal = [&](int i) {
        return st->columnIsNull(i) ? std::optional<double>() : st->columnDouble(i);
      };
      remesh = {optionalReal(5), optionalReal(6), optionalReal(7)};
    }
    TA_ASSIGN_OR_RETURN(
        Query st, w.db->prepare("UPDATE scans SET status = 'processing', attempts = attempts + 1, "
                                "error = NULL, claim_token = ?, lease_expires_at_ms = ?, "
                                "updated_at_ms = ? WHERE id = ?"));
    st->bindBlob(1, tokenView(token)).bind(2, now + params.lease_ms).bind(3, now).bind(4, row_id);
    TA_RETURN_IF_ERROR(st->run());
    TA_RETURN_IF_ERROR(tx.commit());
    forgetReleased(*impl_, released);
  }
  auto scan = decodeStoredScan(id, sidecar, frame, digest);
  if (!scan.ok()) {
    // A raw scan that cannot be read will never mesh: fail it, keep the row.
    static_cast<void>(failScan(id, token, scan.error().message()));
    return std::move(scan).takeError();
  }
  ClaimedScan claimed{std::move(scan).value(), attempts, token, remesh, std::nullopt};
  // A remesh of a scan that still has its submap: the new one keeps the
  // submap's pose, which a pose edit may have moved.
  TA_ASSIGN_OR_RETURN(const auto current, submapOfScan(id));
  if (current) {
    TA_ASSIGN_OR_RETURN(const SubmapRecord record, submap(*current));
    claimed.current_T_WS = record.T_WS;
  }
  return std::optional<ClaimedScan>(std::move(claimed));
}

Status Atlas::renewLease(const ScanId& id, const ClaimToken& token, std::int64_t lease_ms) {
  TA_RETURN_IF_ERROR(validLease(lease_ms));
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(Query st,
                      w.db->prepare("UPDATE scans SET lease_expires_at_ms = ? WHERE scan_id = ? "
                                    "AND status = 'processing' AND claim_token = ?"));
  TA_ASSIGN_OR_RETURN(const std::int64_t now, leaseClockMs(*w.db));
  st->bind(1, now + lease_ms).bindBlob(2, scanIdBlob(id)).bindBlob(3, tokenView(token));
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0) return leaseLost(id);
  return tx.commit();
}

Result<ScanRecord> Atlas::remeshScan(const ScanId& id, const RemeshParams& params,
                                     std::int64_t now_ms) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const ScanRecord before, findScan(*w.db, id));
  if (before.status == ScanStatus::kQueued || before.status == ScanStatus::kProcessing) {
    return Error::conflict("scan_id", "scan " + id.str() + " is " + scanStatusName(before.status) +
                                          " already; remesh it once it is done or failed");
  }
  if (!before.points_kept) {
    return Error::conflict("scan_id", "the raw points of scan " + id.str() +
                                          " were dropped (retention): there is nothing to remesh");
  }
  {
    TA_ASSIGN_OR_RETURN(
        Query st, w.db->prepare("UPDATE scans SET status = 'queued', error = NULL, attempts = 0, "
                                "remesh_target_ratio = ?1, remesh_max_error_m = ?2, "
                                "remesh_max_range_m = ?3, updated_at_ms = ?4 WHERE scan_id = ?5"));
    st->bindOptional(1, params.target_ratio)
        .bindOptional(2, params.max_error_m)
        .bindOptional(3, params.max_range_m)
        .bind(4, now_ms)
        .bindBlob(5, scanIdBlob(id));
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_ASSIGN_OR_RETURN(ScanRecord record, findScan(*w.db, id));
  TA_RETURN_IF_ERROR(tx.commit());
  return record;
}

Status Atlas::failScan(const ScanId& id, const ClaimToken& token, const std::string& error) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(
      Query st, w.db->prepare("UPDATE scans SET status = 'failed', error = ?, updated_at_ms = ?, "
                              "claim_token = NULL, lease_expires_at_ms = NULL "
                              "WHERE scan_id = ? AND status = 'processing' AND claim_token = ?"));
  st->bind(1, error.substr(0, 4000)).bind(2, nowMs()).bindBlob(3, scanIdBlob(id));
  st->bindBlob(4, tokenView(token));
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0) return leaseLost(id);
  return tx.commit();
}

Status Atlas::failScan(const ScanId& id, const std::string& error) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(
      Query st, w.db->prepare("UPDATE scans SET status = 'failed', error = ?, updated_at_ms = ?, "
                              "claim_token = NULL, lease_expires_at_ms = NULL "
                              "WHERE scan_id = ? AND status IN ('queued', 'processing')"));
  st->bind(1, error.substr(0, 4000)).bind(2, nowMs()).bindBlob(3, scanIdBlob(id));
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0) {
    return Error::notFound("scan_id", "no queued or processing scan " + id.str());
  }
  return tx.commit();
}

Status Atlas::requeueScan(const ScanId& id) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(
      Query st,
      w.db->prepare("UPDATE scans SET status = 'queued', error = NULL, updated_at_ms = ?, "
                    "claim_token = NULL, lease_expires_at_ms = NULL "
                    "WHERE scan_id = ? AND status IN ('failed', 'processing') "
                    "AND EXISTS (SELECT 1 FROM scan_points WHERE scan_row = scans.id)"));
  st->bind(1, nowMs()).bindBlob(2, scanIdBlob(id));
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0) {
    return Error::notFound("scan_id",
                           "no failed or processing scan " + id.str() + " with its points kept");
  }
  return tx.commit();
}

Status Atlas::releaseClaim(const ScanId& id, const ClaimToken& token) {
  Status s = [&]() -> Status {
    TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
    Transaction tx(*w.db, Transaction::kImmediate);
    TA_RETURN_IF_ERROR(tx.begun());
    TA_ASSIGN_OR_RETURN(
        Query st, w.db->prepare("UPDATE scans SET status = 'queued', claim_token = NULL, "
                                "lease_expires_at_ms = NULL, updated_at_ms = ? WHERE scan_id = ? "
                                "AND status = 'processing' AND claim_token = ?"));
    st->bind(1, nowMs()).bindBlob(2, scanIdBlob(id)).bindBlob(3, tokenView(token));
    TA_RETURN_IF_ERROR(st->run());
    if (st->changes() == 0) return leaseLost(id);
    return tx.commit();
  }();
  if (!s.ok() && (s.error().code == ErrorCode::kIo || s.error().code == ErrorCode::kBusy)) {
    const Impl::Unreleased claim{id, token};
    std::lock_guard lock(impl_->unreleased_mu);
    if (std::find(impl_->unreleased.begin(), impl_->unreleased.end(), claim) ==
        impl_->unreleased.end()) {
      impl_->unreleased.push_back(claim);
    }
  }
  return s;
}

Result<std::size_t> Atlas::recoverInterrupted(int max_attempts) {
  // Every claim is orphaned when no Atlas (in any process) holds claims on
  // the file; else only those whose lease ended.
  std::optional<ClaimsFile> alone;
  // PostgreSQL: the claims lock exclusive, on a connection of its own (its
  // own session's shared hold would not stand in its way), kept to the end.
  std::unique_ptr<Database> alone_pg;
  bool all = impl_->memory;
  if (impl_->dialect == Dialect::kPostgres) {
    TA_ASSIGN_OR_RETURN(alone_pg, Database::open(impl_->path, Database::Mode::kReadWrite));
    TA_ASSIGN_OR_RETURN(Query st,
                        alone_pg->prepare(std::string("SELECT CAST(pg_try_advisory_lock(") +
                                          kClaimsLockKey + ") AS integer)"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    all = row && st->columnInt(0) != 0;
  } else if (!impl_->memory) {
    TA_ASSIGN_OR_RETURN(alone, ClaimsFile::tryExclusive(impl_->path));
    all = alone.has_value();
  }
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const std::int64_t now, leaseClockMs(*w.db));
  // "All": a lease end past any time.
  const std::int64_t ended_by = all ? INT64_MAX : now;
  {
    TA_ASSIGN_OR_RETURN(Query st, w.db->prepare(kGiveUpExpired));
    st->bind(1, now).bind(2, std::int64_t{max_attempts}).bind(3, ended_by);
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_ASSIGN_OR_RETURN(Query st,
                      w.db->prepare("UPDATE scans SET status = 'queued', updated_at_ms = ?1, "
                                    "claim_token = NULL, lease_expires_at_ms = NULL "
                                    "WHERE status = 'processing' AND "
                                    "(lease_expires_at_ms IS NULL OR lease_expires_at_ms <= ?2)"));
  st->bind(1, now).bind(2, ended_by);
  TA_RETURN_IF_ERROR(st->run());
  const auto requeued = static_cast<std::size_t>(st->changes());
  TA_RETURN_IF_ERROR(tx.commit());
  return requeued;
}

Result<std::vector<ScanRecord>> Atlas::listScans(std::optional<ScanStatus> status,
                                                 std::size_t limit) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(
      Query st,
      r.db().prepare(
          std::string("SELECT ") + kScanColumns +
          " FROM scans WHERE (CAST(?1 AS TEXT) IS NULL OR status = ?1) ORDER BY id LIMIT ?2"));
  st->bindOptional(
      1, status ? std::optional<std::string_view>(scanStatusName(*status)) : std::nullopt);
  st->bind(2, static_cast<std::int64_t>(std::min<std::size_t>(limit, INT64_MAX)));
  return collectRows<ScanRecord>(st, scanFromRow);
}

Result<ScanPage> Atlas::queryScans(const ScanQuery& query) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  // The row id, after the record's columns, is the cursor: rows only grow.
  TA_ASSIGN_OR_RETURN(
      Query st,
      r.db().prepare(std::string("SELECT ") + kScanColumns +
                     ", id FROM scans WHERE (CAST(?1 AS TEXT) IS NULL OR status = ?1) AND "
                     "(CAST(?2 AS TEXT) IS NULL OR rover_id = ?2) AND id > ?3 "
                     "ORDER BY id LIMIT ?4"));
  st->bindOptional(1, query.status ? std::optional<std::string_view>(scanStatusName(*query.status))
                                   : std::nullopt);
  st->bindOptional(
      2, query.rover_id ? std::optional<std::string_view>(*query.rover_id) : std::nullopt);
  st->bind(3, query.after);
  const std::size_t limit = std::clamp<std::size_t>(query.limit, 1, kMaxScanPageLimit);
  // One row past the page says whether there is a next one.
  st->bind(4, static_cast<std::int64_t>(limit + 1));
  ScanPage page;
  std::int64_t last = 0;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) {
    if (page.scans.size() == limit) {
      page.next_after = last;
      return;
    }
    page.scans.push_back(scanFromRow(row));
    last = row.columnInt(12);
  }));
  return page;
}

Result<std::size_t> Atlas::dropRawPoints(std::int64_t before_ms) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(
      Query st,
      w.db->prepare("DELETE FROM scan_points WHERE scan_row IN "
                    "(SELECT id FROM scans WHERE status = 'done' AND received_at_ms < ?)"));
  st->bind(1, before_ms);
  TA_RETURN_IF_ERROR(st->run());
  const auto n = static_cast<std::size_t>(st->changes());
  TA_RETURN_IF_ERROR(tx.commit());
  return n;
}

}  // namespace ta::storage
