// sim_bench: how fast the simulator is. Times the site build, single scans
// (31k points in the 40 x 40 deg raster, 500k points as a 360 deg pan and as
// a long-range 40 x 40 raster, on one thread and on all) and a 91-scan
// campaign written to a temporary folder. Prints a markdown table: median and
// fastest of a few repetitions, wall clock (steady_clock).
//
// Usage: sim_bench [--reps N]   (N >= 1, default 5; the campaign runs
// min(N, 3) times)

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

#ifndef TA_BUILD_TYPE
#define TA_BUILD_TYPE "unknown"
#endif

namespace {

using Clock = std::chrono::steady_clock;

struct Timing {
  double median_s = 0;
  double min_s = 0;
  int reps = 0;
};

// Runs `work` `reps` times; `work` returns false on failure (reported by it).
Timing timeIt(int reps, const std::function<bool()>& work) {
  std::vector<double> seconds;
  for (int r = 0; r < reps; ++r) {
    const auto start = Clock::now();
    if (!work()) std::exit(1);
    seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  std::sort(seconds.begin(), seconds.end());
  const std::size_t n = seconds.size();
  const double median = n % 2 ? seconds[n / 2] : 0.5 * (seconds[n / 2 - 1] + seconds[n / 2]);
  return {median, seconds.front(), reps};
}

std::string firstLineWith(const char* path, const char* key) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(key, 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  }
  return "unknown";
}

std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five;
  in >> one >> five;
  return in ? one + " " + five : "unknown";
}

std::string formatSeconds(double s) {
  char buf[32];
  if (s < 1.0) {
    std::snprintf(buf, sizeof buf, "%.1f ms", s * 1e3);
  } else {
    std::snprintf(buf, sizeof buf, "%.2f s", s);
  }
  return buf;
}

void row(const char* what, const std::string& threads, std::size_t points, const Timing& t) {
  char rate[32] = "";
  if (points > 0)
    std::snprintf(rate, sizeof rate, "%.2f", static_cast<double>(points) / t.median_s / 1e6);
  const std::string count = points > 0 ? std::to_string(points) : "-";
  std::printf("| %s | %s | %s | %s | %s | %d | %s |\n", what, threads.c_str(), count.c_str(),
              formatSeconds(t.median_s).c_str(), formatSeconds(t.min_s).c_str(), t.reps,
              points > 0 ? rate : "-");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 5;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--reps") == 0 && i + 1 < argc) {
      reps = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--reps N]\n", argv[0]);
      return 2;
    }
  }
  if (reps < 1) {
    std::fprintf(stderr, "sim_bench: --reps must be at least 1\n");
    return 2;
  }
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const std::string all = "all (" + std::to_string(cores) + ")";

  std::string command = argv[0];
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  std::printf("command: `%s`  \n", command.c_str());
  std::printf("machine: %u hardware threads, %s; load average at start %s  \n", cores,
              firstLineWith("/proc/cpuinfo", "model name").c_str(), loadAverage().c_str());
  std::printf("build: %s\n\n", TA_BUILD_TYPE);
  std::printf("| case | threads | points | median | fastest | reps | Mpoints/s |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: | ---: |\n");

  const ta::sim::SiteParams site_params;
  row("site build (2.5 cm cells, seed 1)", "1", 0, timeIt(std::min(reps, 3), [&] {
        auto built = ta::sim::Site::build(site_params);
        if (!built.ok()) std::fprintf(stderr, "site: %s\n", built.error().message().c_str());
        return built.ok();
      }));
  const ta::sim::Site site = ta::sim::Site::build(site_params).value();

  // A pose in the flat zone looking east along the site: the whole 50 m of
  // range is in view, the hill and the rock field beyond.
  ta::sim::ScanRequest request;
  request.rover = {6.0, 10.0, 0.0};
  auto scan = [&](const char* what, ta::sim::LidarParams params, unsigned threads) {
    params.threads = threads;
    std::size_t points = 0;
    const Timing t = timeIt(reps, [&] {
      auto s = ta::sim::simulateScan(site, request, params);
      if (!s.ok()) {
        std::fprintf(stderr, "%s: %s\n", what, s.error().message().c_str());
        return false;
      }
      points = s->scan.cloud.size();
      return true;
    });
    row(what, threads == 0 ? all : std::to_string(threads), points, t);
  };

  ta::sim::LidarParams standard;  // 31k points, 40 x 40 deg, the paper's average scan
  scan("scan 40x40 deg, 31k target", standard, 1);
  scan("scan 40x40 deg, 31k target", standard, 0);
  ta::sim::LidarParams pan;
  pan.pan = true;
  pan.target_points = 500'000;
  scan("scan 360 deg pan, 500k target", pan, 1);
  scan("scan 360 deg pan, 500k target", pan, 0);
  ta::sim::LidarParams dense = standard;
  dense.target_points = 500'000;
  scan("scan 40x40 deg, 500k target", dense, 1);
  scan("scan 40x40 deg, 500k target", dense, 0);

  std::random_device rd;
  const auto dir = std::filesystem::temp_directory_path() / ("sim-bench-" + std::to_string(rd()));
  for (const unsigned threads : {1u, 0u}) {
    ta::sim::CampaignParams campaign;  // 91 scans of 31k points, as in the paper
    campaign.lidar.threads = threads;
    std::size_t points = 0;
    const Timing t = timeIt(std::min(reps, 3), [&] {
      auto report = ta::sim::runCampaign(site, campaign, dir);
      if (!report.ok()) {
        std::fprintf(stderr, "campaign: %s\n", report.error().message().c_str());
        return false;
      }
      points = 0;
      for (const auto& r : report->scans) points += r.point_count;
      return true;
    });
    row("campaign of 91 scans, 31k target, files written",
        threads == 0 ? all : std::to_string(threads), points, t);
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}
