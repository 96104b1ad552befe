// The scan queue from outside: a rover pushes a scan, anyone with read
// access follows it to its submap.

#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>

#include "auth.hpp"
#include "handlers.hpp"
#include "json.hpp"
#include "multipart.hpp"
#include "query.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/storage/ingest.hpp"
#include "ta/storage/tokens.hpp"

namespace ta::api {
namespace {

// A remesh body is three numbers.
constexpr std::size_t kMaxRemeshJsonBytes = std::size_t{4} << 10;

bool startsWith(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

// The points part, by what it holds rather than what it claims: PLY, PCD,
// LAS (and LAZ and E57, to refuse them naming a conversion) by their magic;
// XYZ text, which has none, must say text/*; Draco is an output of ours,
// not an input. `T_WS` is the sidecar's pose: LAS points are in the site
// frame; a PCD's points go into the sensor frame by its own VIEWPOINT, and
// the sidecar's pose is the scan's.
Result<PointCloud> readPointsPart(const MultipartPart& part, const Pose& T_WS) {
  const std::string_view b = part.body;
  if (startsWith(b, "DRACO") || part.content_type == "application/x-draco" ||
      part.content_type == "model/x-draco") {
    return Error::unsupported(
        "points", "Draco is not accepted as scan input; send PLY, PCD, LAS or XYZ points");
  }
  std::optional<formats::PointFormat> format = formats::pointFormatFromMagic(b);
  if (!format && startsWith(part.content_type, "text/")) format = formats::PointFormat::kXyz;
  if (!format) {
    return Error::unsupported(
        "points",
        "expected a PLY, PCD or LAS file, or XYZ text sent as text/plain, got " +
            quoteInput(part.content_type.empty() ? "no Content-Type" : part.content_type));
  }
  auto read = formats::readPoints(b, *format, T_WS);
  if (!read.ok()) {
    const Error& e = read.error();
    // LAZ and E57 stay 415 (their detail names a conversion); a malformed file is 400.
    if (e.code == ErrorCode::kUnsupported) return Error::unsupported("points", e.message());
    return Error::invalid("points", e.message());
  }
  return std::move(read->cloud);
}

const MultipartPart* findPart(const std::vector<MultipartPart>& parts, std::string_view name) {
  for (const auto& p : parts) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

Response scanAccepted(const storage::ScanRecord& record) {
  Response r = jsonResponse(202, scanJson(record));
  r.headers.emplace_back("Location", "/v1/scans/" + record.scan_id.str());
  return r;
}

Result<storage::ScanStatus> parseScanStatus(std::string_view text) {
  for (const auto status : {storage::ScanStatus::kQueued, storage::ScanStatus::kProcessing,
                            storage::ScanStatus::kDone, storage::ScanStatus::kFailed}) {
    if (text == storage::scanStatusName(status)) return status;
  }
  return Error::invalid("status",
                        "is " + quoteInput(text) + "; expected queued, processing, done or failed");
}

Response scanPageResponse(const storage::ScanPage& page) {
  Json list = Json::array();
  for (const auto& s : page.scans) list.push_back(scanJson(s));
  // The cursor is the last row of the page in base 10; clients treat it as opaque.
  return jsonResponse(200, {{"scans", std::move(list)},
                            {"next_cursor", page.next_after ? Json(std::to_string(*page.next_after))
                                                            : Json(nullptr)}});
}

bool settled(const storage::ScanRecord& r) {
  return r.status == storage::ScanStatus::kDone || r.status == storage::ScanStatus::kFailed;
}

}  // namespace

Result<Response> listScans(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"status", "rover_id", "limit", "cursor"}));
  storage::ScanQuery query;
  if (const auto* v = call.query.find("status")) {
    TA_ASSIGN_OR_RETURN(query.status, parseScanStatus(*v));
  }
  if (const auto* v = call.query.find("rover_id")) {
    TA_RETURN_IF_ERROR(checkRoverId(*v, "rover_id"));
    query.rover_id = *v;
  }
  if (const auto* v = call.query.find("limit")) {
    TA_ASSIGN_OR_RETURN(
        const auto limit,
        parseInteger(*v, "limit", 1, static_cast<std::int64_t>(storage::kMaxScanPageLimit)));
    query.limit = static_cast<std::size_t>(limit);
  }
  if (const auto* v = call.query.find("cursor")) {
    auto after = parseInteger(*v, "cursor", 1, std::numeric_limits<std::int64_t>::max());
    if (!after.ok())
      return Error::invalid("cursor", "not a next_cursor this service gave: " + quoteInput(*v));
    query.after = *after;
  }
  // A rover lists its own scans only; asking for another rover's lists
  // nothing, as if that rover had none (getScan's 404 in list form).
  if (call.caller && call.caller->role == storage::Role::kRover) {
    const std::string own(storage::tokenRoverId(call.caller->name));
    if (query.rover_id && *query.rover_id != own) return scanPageResponse({});
    query.rover_id = own;
  }
  TA_ASSIGN_OR_RETURN(const auto page, call.atlas.queryScans(query));
  return scanPageResponse(page);
}

Result<Response> getScan(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"wait_ms"}));
  TA_ASSIGN_OR_RETURN(const ScanId id, ScanId::parse(call.captures.at(0), "scan_id"));
  std::int64_t wait_ms = 0;
  if (const auto* w = call.query.find("wait_ms")) {
    TA_ASSIGN_OR_RETURN(wait_ms, parseInteger(*w, "wait_ms", 0, kMaxScanWaitMs));
  }
  TA_ASSIGN_OR_RETURN(const auto record, call.atlas.scanRecord(id));
  // Another rover's scan answers as a scan that is not there (storage's words).
  TA_RETURN_IF_ERROR(
      mayReadRoverRecord(call, record.rover_id, Error::notFound("scan_id", "no scan " + id.str())));
  if (wait_ms == 0 || settled(record)) return jsonResponse(200, scanJson(record));

  // Poll the queue's record: one indexed read when a change notice of the
  // scans comes (it may be this one's) and one per interval for writers not
  // heard, and no thread held while waiting.
  Response r;
  r.deferred = std::make_shared<Deferred>();
  r.deferred->deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms);
  r.deferred->interval = call.long_poll_interval;
  r.deferred->topic = "scans";
  r.deferred->poll = [&atlas = call.atlas, id](bool last) -> std::optional<Response> {
    auto now = atlas.scanRecord(id);
    if (!now.ok()) return problemFor(now.error());  // e.g. deleted meanwhile
    if (last || settled(*now)) return jsonResponse(200, scanJson(*now));
    return std::nullopt;
  };
  return r;
}

Result<Response> putScan(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const ScanId id, ScanId::parse(call.captures.at(0), "scan_id"));
  TA_ASSIGN_OR_RETURN(const std::string boundary,
                      multipartBoundary(call.request.header("content-type")));
  TA_ASSIGN_OR_RETURN(const auto parts, parseMultipart(call.request.body, boundary));
  for (const auto& p : parts) {
    if (p.name != "meta" && p.name != "points") {
      return Error::invalid("body",
                            "unknown part " + quoteInput(p.name) + " (expected meta and points)");
    }
  }
  const MultipartPart* meta_part = findPart(parts, "meta");
  const MultipartPart* points_part = findPart(parts, "points");
  if (meta_part == nullptr)
    return Error::invalid("meta", "the part \"meta\" (the scan's sidecar JSON) is missing");
  if (points_part == nullptr)
    return Error::invalid("points", "the part \"points\" (PLY, PCD, LAS or XYZ) is missing");
  if (meta_part->body.size() > kMaxScanMetaBytes) {
    return Error::tooLarge("meta", "larger than " + std::to_string(kMaxScanMetaBytes) + " bytes");
  }

  Scan scan;
  {
    auto meta = formats::parseSidecar(meta_part->body);
    if (!meta.ok()) {
      const auto& e = meta.error();
      return Error{e.code, e.where.empty() ? "meta" : "meta." + e.where, e.detail};
    }
    scan.meta = std::move(meta).value();
  }
  if (scan.meta.scan_id != id) {
    return Error::invalid("meta.scan_id",
                          "is " + scan.meta.scan_id.str() + " but the path says " + id.str());
  }
  if (auto may = mayPushFor(call, scan.meta.rover_id); !may.ok()) {
    const auto& e = may.error();
    return Error{e.code, e.where == "rover_id" ? "meta.rover_id" : e.where, e.detail};
  }
  TA_ASSIGN_OR_RETURN(scan.cloud, readPointsPart(*points_part, scan.meta.T_WS));
  {
    // Refused now what the meshing pool would fail after a 202.
    meshing::CropParams crop = call.crop ? *call.crop : meshing::CropParams{};
    crop.max_range_m = std::min(crop.max_range_m, scan.meta.sensor.max_range_m);
    TA_RETURN_IF_ERROR(meshing::checkTriangulable(scan.cloud, crop));
  }

  // Backpressure before the commit, except for a scan already accepted: a
  // retry of it must be answered as the first push was.
  if (call.ingest != nullptr && call.ingest->full()) {
    auto known = call.atlas.scanRecord(id);
    if (!known.ok() && known.error().code != ErrorCode::kNotFound) return known.error();
    if (!known.ok()) {
      Response r = problem(503, "busy", "the meshing queue is full; retry later", "scan_id");
      r.headers.emplace_back("Retry-After", std::to_string(call.ingest->retryAfterSeconds()));
      return r;
    }
  }
  TA_ASSIGN_OR_RETURN(const auto outcome, call.atlas.enqueueScan(scan, nowMs()));
  if (outcome.inserted && call.ingest != nullptr) call.ingest->scanQueued();
  return scanAccepted(outcome.record);
}

Result<Response> postScanRemesh(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const ScanId id, ScanId::parse(call.captures.at(0), "scan_id"));
  storage::RemeshParams params;
  // No body (or an empty one): the meshing pool's parameters of today.
  if (!call.request.body.empty()) {
    TA_ASSIGN_OR_RETURN(const Json body, parseJsonBody(call.request, kMaxRemeshJsonBytes));
    if (!body.is_object()) return Error::invalid("body", "must be a JSON object");
    TA_RETURN_IF_ERROR(allowOnlyKeys(body, {"target_ratio", "max_error_m", "max_range_m"}, ""));
    for (const auto& [key, slot] : {std::pair{"target_ratio", &params.target_ratio},
                                    std::pair{"max_error_m", &params.max_error_m},
                                    std::pair{"max_range_m", &params.max_range_m}}) {
      const auto it = body.find(key);
      if (it == body.end() || it->is_null()) continue;
      if (!it->is_number()) return Error::invalid(key, "must be a number");
      *slot = it->get<double>();
    }
    // The ranges storage checks at meshing, each named as the body names it.
    storage::IngestParams check;
    if (params.target_ratio) check.meshing.decimation.target_ratio = *params.target_ratio;
    if (params.max_error_m) check.meshing.decimation.max_error_m = *params.max_error_m;
    if (params.max_range_m) check.meshing.crop.max_range_m = *params.max_range_m;
    if (auto s = storage::validateIngestParams(check); !s.ok()) {
      Error e = std::move(s).takeError();
      for (const char* key : {"target_ratio", "max_error_m", "max_range_m"}) {
        const std::string_view w = e.where;
        if (w.size() >= std::strlen(key) && w.substr(w.size() - std::strlen(key)) == key)
          e.where = key;
      }
      return e;
    }
  }
  if (call.ingest != nullptr && call.ingest->full()) {
    Response r = problem(503, "busy", "the meshing queue is full; retry later", "scan_id");
    r.headers.emplace_back("Retry-After", std::to_string(call.ingest->retryAfterSeconds()));
    return r;
  }
  TA_ASSIGN_OR_RETURN(const auto record, call.atlas.remeshScan(id, params, nowMs()));
  if (call.ingest != nullptr) call.ingest->scanQueued();
  return scanAccepted(record);
}

}  // namespace ta::api
