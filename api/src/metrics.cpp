#include "ta/api/metrics.hpp"

#include <cstdio>
#include <filesystem>

#include "handlers.hpp"

namespace ta::api {
namespace {

// Label values are route patterns, methods and stage names of ours, but a
// method comes from the client: escape what the format requires.
std::string label(std::string_view v) {
  std::string out;
  for (const char c : v) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

template <typename Buckets, typename H>
void renderHistogram(std::string& out, const std::string& name, const std::string& labels,
                     const Buckets& bounds, const H& h) {
  std::uint64_t cumulative = 0;
  const std::string sep = labels.empty() ? "" : ",";
  for (std::size_t i = 0; i < bounds.size(); ++i) {
    cumulative += h.counts[i];
    out += name + "_bucket{" + labels + sep + "le=\"" + shortNumber(bounds[i]) + "\"} " +
           std::to_string(cumulative) + "\n";
  }
  out += name + "_bucket{" + labels + sep + "le=\"+Inf\"} " + std::to_string(h.count) + "\n";
  out += name + "_sum{" + labels + "} " + shortNumber(h.sum) + "\n";
  out += name + "_count{" + labels + "} " + std::to_string(h.count) + "\n";
}

template <typename Buckets, typename H>
void add(H& h, const Buckets& bounds, double seconds) {
  std::size_t i = 0;
  while (i < bounds.size() && seconds > bounds[i]) ++i;
  ++h.counts[i];
  h.sum += seconds;
  ++h.count;
}

}  // namespace

void Metrics::observeRequest(std::string_view route, std::string_view method, int status,
                             double seconds) {
  const std::string r(route.empty() ? "none" : route);
  // Methods outside HTTP's usual set are one series, not one each.
  static constexpr std::string_view kMethods[] = {"GET",   "HEAD",   "POST",   "PUT",
                                                  "PATCH", "DELETE", "OPTIONS"};
  std::string m = "other";
  for (const auto k : kMethods) {
    if (k == method) m = std::string(k);
  }
  std::lock_guard lock(mutex_);
  ++requests_[{r, m, status}];
  add(request_seconds_[{r, m}], kRequestBuckets, seconds);
}

void Metrics::observeStage(std::string_view stage, double seconds) {
  std::lock_guard lock(mutex_);
  add(stage_seconds_[std::string(stage)], kStageBuckets, seconds);
}

void Metrics::countScan(std::string_view outcome) {
  std::lock_guard lock(mutex_);
  ++scans_[std::string(outcome)];
}

void Metrics::countConnection(std::string_view outcome) {
  std::lock_guard lock(mutex_);
  ++connections_[std::string(outcome)];
}

void Metrics::countNotice() {
  std::lock_guard lock(mutex_);
  ++notices_;
}

void Metrics::countWakeups(std::size_t n) {
  std::lock_guard lock(mutex_);
  wakeups_ += n;
}

void Metrics::setWaitingPolls(std::size_t n) {
  std::lock_guard lock(mutex_);
  waiting_polls_ = n;
}

std::string Metrics::render() const {
  std::lock_guard lock(mutex_);
  std::string out;
  out +=
      "# HELP ta_http_requests_total HTTP requests answered, by route pattern, method and "
      "status.\n";
  out += "# TYPE ta_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [route, method, status] = key;
    out += "ta_http_requests_total{route=\"" + label(route) + "\",method=\"" + method +
           "\",status=\"" + std::to_string(status) + "\"} " + std::to_string(n) + "\n";
  }
  out +=
      "# HELP ta_http_request_duration_seconds Time from a request's header to its response "
      "written.\n";
  out += "# TYPE ta_http_request_duration_seconds histogram\n";
  for (const auto& [key, h] : request_seconds_) {
    renderHistogram(out, "ta_http_request_duration_seconds",
                    "route=\"" + label(key.first) + "\",method=\"" + key.second + "\"",
                    kRequestBuckets, h);
  }
  out +=
      "# HELP ta_http_connections_total Connections the transport accepted, evicted for newer "
      "ones, or refused, by outcome.\n";
  out += "# TYPE ta_http_connections_total counter\n";
  for (const auto& [outcome, n] : connections_) {
    out +=
        "ta_http_connections_total{outcome=\"" + label(outcome) + "\"} " + std::to_string(n) + "\n";
  }
  out +=
      "# HELP ta_change_notices_total Change notices heard from the atlas (what any of its "
      "writers committed).\n# TYPE ta_change_notices_total counter\nta_change_notices_total " +
      std::to_string(notices_) + "\n";
  out +=
      "# HELP ta_long_poll_wakeups_total Long polls a change notice woke before their "
      "interval.\n# TYPE ta_long_poll_wakeups_total counter\nta_long_poll_wakeups_total " +
      std::to_string(wakeups_) + "\n";
  out +=
      "# HELP ta_long_polls_waiting Long polls waiting for a change now.\n# TYPE "
      "ta_long_polls_waiting gauge\nta_long_polls_waiting " +
      std::to_string(waiting_polls_) + "\n";
  out += "# HELP ta_ingest_scans_total Pushed scans the meshing pool finished, by outcome.\n";
  out += "# TYPE ta_ingest_scans_total counter\n";
  for (const auto& [outcome, n] : scans_) {
    out += "ta_ingest_scans_total{outcome=\"" + label(outcome) + "\"} " + std::to_string(n) + "\n";
  }
  out += "# HELP ta_meshing_stage_seconds Time spent in each meshing stage, per scan.\n";
  out += "# TYPE ta_meshing_stage_seconds histogram\n";
  for (const auto& [stage, h] : stage_seconds_) {
    renderHistogram(out, "ta_meshing_stage_seconds", "stage=\"" + label(stage) + "\"",
                    kStageBuckets, h);
  }
  return out;
}

Result<Response> getMetrics(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  std::string out = call.metrics != nullptr ? call.metrics->render() : std::string();
  TA_ASSIGN_OR_RETURN(const auto summary, call.atlas.summary());
  out += "# HELP ta_ingest_pending_scans Accepted scans not yet stored or failed.\n";
  out += "# TYPE ta_ingest_pending_scans gauge\n";
  out += "ta_ingest_pending_scans " +
         std::to_string(call.ingest != nullptr ? call.ingest->pending()
                                               : summary.scans_queued + summary.scans_processing) +
         "\n";
  out += "# HELP ta_atlas_submaps Submaps in the atlas.\n# TYPE ta_atlas_submaps gauge\n";
  out += "ta_atlas_submaps " + std::to_string(summary.submaps) + "\n";
  out +=
      "# HELP ta_atlas_scans Scans in the atlas's queue, by status.\n# TYPE ta_atlas_scans gauge\n";
  const std::pair<const char*, std::size_t> scans[] = {{"queued", summary.scans_queued},
                                                       {"processing", summary.scans_processing},
                                                       {"done", summary.scans_done},
                                                       {"failed", summary.scans_failed}};
  for (const auto& [status, n] : scans) {
    out += std::string("ta_atlas_scans{status=\"") + status + "\"} " + std::to_string(n) + "\n";
  }
  const auto keys = call.atlas.regionKeyCounts();
  out +=
      "# HELP ta_region_queries_total Region queries (GET /v1/submaps) by where their keys came "
      "from: the atlas's keys in memory, or the database.\n"
      "# TYPE ta_region_queries_total counter\n";
  out += "ta_region_queries_total{from=\"memory\"} " + std::to_string(keys.from_memory) + "\n";
  out += "ta_region_queries_total{from=\"database\"} " + std::to_string(keys.from_database) + "\n";
  out +=
      "# HELP ta_region_index_reads_total Times the keys in memory were read again, after a "
      "commit changed the atlas.\n# TYPE ta_region_index_reads_total counter\n"
      "ta_region_index_reads_total " +
      std::to_string(keys.index_reads) + "\n";
  // The database and its write-ahead log: what the atlas takes on disk.
  std::uintmax_t bytes = 0;
  for (const char* suffix : {"", "-wal"}) {
    std::error_code ec;
    const auto n = std::filesystem::file_size(call.atlas.path() + suffix, ec);
    if (!ec) bytes += n;
  }
  out += "# HELP ta_atlas_file_bytes Bytes of the atlas file and its write-ahead log.\n";
  out += "# TYPE ta_atlas_file_bytes gauge\n";
  out += "ta_atlas_file_bytes " + std::to_string(bytes) + "\n";
  Response r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = std::move(out);
  return r;
}

}  // namespace ta::api
