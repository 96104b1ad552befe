#pragma once
// The server's counters in the Prometheus text format (version 0.0.4),
// rendered by GET /metrics. The transport records requests, the meshing
// pool records scans; the atlas's own figures are read at scrape time.
//
//   ta_http_requests_total{route, method, status}      counter
//   ta_http_request_duration_seconds{route, method}     histogram
//   ta_ingest_scans_total{outcome="stored|failed|error"} counter
//   ta_http_connections_total{outcome="accepted|evicted|refused_address|refused_full"}
//                                                       counter
//   ta_meshing_stage_seconds{stage}                     histogram
//   ta_ingest_pending_scans, ta_atlas_submaps, ta_atlas_scans{status},
//   ta_atlas_file_bytes                                 gauges (at scrape)
//
// `route` is the route's pattern ("/v1/submaps/{}"), never the raw path, so
// the label set stays small; requests no route matched count as "none".

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace ta::api {

class Metrics {
 public:
  void observeRequest(std::string_view route, std::string_view method, int status, double seconds);
  void observeStage(std::string_view stage, double seconds);
  void countScan(std::string_view outcome);
  // What the transport's connection slots did with a connection
  // (server/connection_slots.hpp): "accepted", "evicted" (a pending one
  // closed for a newer one), "refused_address" (its address at its cap),
  // "refused_full" (no slot and none to evict).
  void countConnection(std::string_view outcome);
  // A change notice heard (Service::changed), and long polls it woke
  // (server's HttpServer::wake): how much the notices do for the polls.
  void countNotice();
  void countWakeups(std::size_t n);
  // How many long polls wait now (a gauge the transport keeps).
  void setWaitingPolls(std::size_t n);

  // The recorded series, ready to be followed by the scrape-time gauges.
  std::string render() const;

 private:
  // Upper bounds, seconds; +Inf is implicit.
  static constexpr std::array<double, 14> kRequestBuckets = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
  static constexpr std::array<double, 12> kStageBuckets = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1,
                                                           0.25,  0.5,   1,    2.5,   5,    30};
  template <std::size_t N>
  struct Histogram {
    std::array<std::uint64_t, N + 1> counts{};  // the last: above every bound
    double sum = 0;
    std::uint64_t count = 0;
  };

  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::pair<std::string, std::string>, Histogram<kRequestBuckets.size()>> request_seconds_;
  std::map<std::string, Histogram<kStageBuckets.size()>> stage_seconds_;
  std::map<std::string, std::uint64_t> scans_;
  std::map<std::string, std::uint64_t> connections_;
  std::uint64_t notices_ = 0;
  std::uint64_t wakeups_ = 0;
  std::size_t waiting_polls_ = 0;
};

}  // namespace ta::api
