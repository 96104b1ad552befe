// `worker_bench`: ingest throughput of `atlas worker` processes sharing one
// PostgreSQL atlas (issue 24), against the yardstick of the same scans meshed
// by one worker on a SQLite atlas, in the same command. For each scan size:
// the scans are simulated once, enqueued into a fresh atlas, then K worker
// processes (--threads 1 each) are started and timed until the atlas says
// every scan is done. The PostgreSQL server is a throwaway cluster this
// program starts (tests/support/pg_cluster.hpp) and runs durably (fsync and
// synchronous commit on, shared_buffers 128MB), as SQLite's atlas commits with
// synchronous=FULL.
//
// Besides wall time, where the CPU goes: the workers' own (getrusage of the
// reaped children: meshing, Draco, libpq) and the PostgreSQL server's (the
// postmaster and its backends, from /proc). Their ratio is how many worker
// cores one database core keeps up with, which is what a host added to the
// mesh can expect, as long as the database host is not saturated: on this
// program's host all processes share its cores, so more workers than cores
// measure contention, not scaling.
//
//   build/bench/worker_bench                      31k x 24 and 500k x 6 scans; workers 1, 2, 4
//   build/bench/worker_bench --quick              31k x 8 and 500k x 2; workers 1, 2
//   build/bench/worker_bench --points 31000 --scans 24 --workers 1,2,4
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"

namespace {

namespace fs = std::filesystem;
using ta::bench::Clock;
using ta::bench::fail;
using ta::bench::must;

const std::string kAtlas = TA_ATLAS_PATH;

// CPU seconds of the PostgreSQL server: the postmaster, the backends it has
// reaped (its children's times) and those still running.
double serverCpuSeconds(pid_t postmaster) {
  const double tick = static_cast<double>(sysconf(_SC_CLK_TCK));
  auto fields = [](const fs::path& stat) {
    std::ifstream in(stat);
    std::string line;
    std::getline(in, line);
    std::vector<std::string> f;
    const auto close = line.rfind(')');
    if (close == std::string::npos) return f;
    std::stringstream ss(line.substr(close + 2));
    std::string x;
    while (ss >> x) f.push_back(x);
    return f;  // f[0] is field 3 (state): ppid f[1], utime f[11], stime f[12], cutime f[13], cstime
               // f[14]
  };
  double ticks = 0;
  const auto own = fields("/proc/" + std::to_string(postmaster) + "/stat");
  if (own.size() < 15) fail("cannot read the PostgreSQL server's CPU time");
  for (int i = 11; i <= 14; ++i) ticks += std::stod(own[i]);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const auto f = fields(entry.path() / "stat");
    if (f.size() < 15 || std::stol(f[1]) != postmaster) continue;
    for (int i = 11; i <= 14; ++i) ticks += std::stod(f[i]);
  }
  return ticks / tick;
}

double childrenCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * t.tv_usec; };
  return s(u.ru_utime) + s(u.ru_stime);
}

// How many lines of the logs in `dir` contain `text`.
std::size_t countInLogs(const fs::path& dir, const std::string& text) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::ifstream in(entry.path());
    std::string line;
    while (std::getline(in, line)) n += line.find(text) != std::string::npos;
  }
  return n;
}

pid_t startWorker(const std::string& db, const fs::path& log) {
  const pid_t pid = fork();
  if (pid < 0) fail("fork failed");
  if (pid > 0) return pid;
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) _exit(126);
  dup2(fd, STDOUT_FILENO);
  dup2(fd, STDERR_FILENO);
  close(fd);
  std::vector<std::string> args = {kAtlas, "worker", "--db", db, "--threads", "1"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  execv(kAtlas.c_str(), argv.data());
  _exit(127);
}

struct RunResult {
  double wall_s = 0;
  double worker_cpu_s = 0;
  double server_cpu_s = 0;  // PostgreSQL only
};

// Enqueues `scans` into the atlas at `db` (fresh), runs `workers` worker
// processes until every scan is done, stops them (SIGTERM) and reaps them.
RunResult runWorkers(const std::string& db, const std::vector<ta::Scan>& scans, std::size_t workers,
                     pid_t postmaster, const fs::path& logs) {
  auto atlas = must(ta::storage::Atlas::open(db));
  for (const auto& scan : scans) must(atlas->enqueueScan(scan, 0));
  const double cpu0 = childrenCpuSeconds();
  const double server0 = postmaster > 0 ? serverCpuSeconds(postmaster) : 0;
  const auto start = Clock::now();
  std::vector<pid_t> pids;
  for (std::size_t i = 0; i < workers; ++i)
    pids.push_back(startWorker(db, logs / ("worker_" + std::to_string(i) + ".log")));
  // Done is read from the workers' logs, not asked of the atlas: polling
  // the database would add to the server's CPU that this measures.
  while (true) {
    const std::size_t stored = countInLogs(logs, " stored scan=");
    if (countInLogs(logs, " failed scan=") > 0) fail("a scan failed; see " + logs.string());
    if (stored == scans.size()) break;
    for (pid_t pid : pids) {
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) fail("a worker exited; see " + logs.string());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  RunResult r;
  r.wall_s = ta::bench::msSince(start) / 1000.0;
  if (must(atlas->summary()).scans_done != scans.size()) fail("the atlas disagrees with the logs");
  for (pid_t pid : pids) kill(pid, SIGTERM);
  for (pid_t pid : pids) {
    int status = 0;
    waitpid(pid, &status, 0);
  }
  r.worker_cpu_s = childrenCpuSeconds() - cpu0;
  if (postmaster > 0) {
    // The workers' backends end with their connections; give the postmaster
    // a moment to reap them, so their time shows in its children's.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    r.server_cpu_s = serverCpuSeconds(postmaster) - server0;
  }
  return r;
}

std::vector<ta::Scan> simulate(const ta::sim::Site& site, std::size_t points, std::size_t count) {
  ta::sim::CampaignParams params;
  params.lidar.target_points = points;
  params.lidar.threads = 0;
  std::vector<ta::Scan> scans;
  for (std::size_t i = 0; i < count; ++i) {
    const auto pose =
        must(ta::sim::chooseCampaignPose(site, params, i, static_cast<ta::TerrainClass>(i % 3)));
    ta::sim::ScanRequest request;
    request.rover = pose;
    request.scan_index = i;
    request.captured_at_ms = params.base_time_ms + static_cast<std::int64_t>(i) * 180'000;
    scans.push_back(must(ta::sim::simulateScan(site, request, params.lidar)).scan);
  }
  return scans;
}

}  // namespace

int main(int argc, char** argv) {
  ta::bench::benchName() = "worker_bench";
  std::vector<std::size_t> points = {31000, 500000};
  std::vector<std::size_t> counts = {24, 6};
  std::vector<std::size_t> workers = {1, 2, 4};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      counts = {8, 2};
      workers = {1, 2};
    } else if (a == "--points" && i + 1 < argc) {
      points = ta::bench::countList(argv[++i]);
    } else if (a == "--scans" && i + 1 < argc) {
      counts = ta::bench::countList(argv[++i]);
    } else if (a == "--workers" && i + 1 < argc) {
      workers = ta::bench::countList(argv[++i]);
    } else {
      fail("usage: worker_bench [--quick] [--points N,...] [--scans N,...] [--workers K,...]");
    }
  }
  if (counts.size() != points.size()) fail("--scans needs one count for each of --points");

  ta::test::TempDir dir;
  ta::test::PgCluster cluster({.durable = true, .shared_buffers = "128MB"});
  const pid_t postmaster = cluster.serverPid();
  const auto site = must(ta::sim::Site::build({}));
  std::printf(
      "worker_bench: atlas worker processes (--threads 1) on one PostgreSQL against one on "
      "SQLite; %u cores\n\n",
      std::thread::hardware_concurrency());
  std::printf(
      "| scans | atlas | workers | wall | scans a minute | x yardstick | worker CPU a scan | "
      "server CPU a scan | server share of CPU | worker cores a server core keeps up with |\n"
      "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  int run = 0;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const auto scans = simulate(site, points[p], counts[p]);
    std::size_t total_points = 0;
    for (const auto& s : scans) total_points += s.cloud.size();
    const std::string label = std::to_string(scans.size()) + " x " +
                              std::to_string(total_points / scans.size() / 1000) + "k";
    const auto row = [&](const char* atlas, std::size_t k, const RunResult& r, double yard_s) {
      const double n = static_cast<double>(scans.size());
      char server[32] = "-", share[32] = "-", served[32] = "-";
      if (r.server_cpu_s > 0) {
        std::snprintf(server, sizeof server, "%.0f ms", 1000.0 * r.server_cpu_s / n);
        std::snprintf(share, sizeof share, "%.1f %%",
                      100.0 * r.server_cpu_s / (r.server_cpu_s + r.worker_cpu_s));
        std::snprintf(served, sizeof served, "%.0f", r.worker_cpu_s / r.server_cpu_s);
      }
      std::printf("| %s | %s | %zu | %.2f s | %.1f | %.2f | %.0f ms | %s | %s | %s |\n",
                  label.c_str(), atlas, k, r.wall_s, 60.0 * n / r.wall_s, yard_s / r.wall_s,
                  1000.0 * r.worker_cpu_s / n, server, share, served);
      std::fflush(stdout);
    };
    // The yardstick before and after the PostgreSQL runs: how far the host
    // drifted while they ran.
    const auto sqlite = [&] {
      const fs::path db = dir.path() / ("yardstick_" + std::to_string(++run) + ".db");
      const fs::path logs = dir.path() / ("logs_" + std::to_string(run));
      fs::create_directories(logs);
      return runWorkers(db.string(), scans, 1, -1, logs);
    };
    const RunResult before = sqlite();
    row("SQLite (yardstick)", 1, before, before.wall_s);
    for (std::size_t k : workers) {
      const std::string url = cluster.createDatabase("ingest_" + std::to_string(++run));
      const fs::path logs = dir.path() / ("logs_" + std::to_string(run));
      fs::create_directories(logs);
      row("PostgreSQL", k, runWorkers(url, scans, k, postmaster, logs), before.wall_s);
    }
    const RunResult after = sqlite();
    row("SQLite (yardstick, again)", 1, after, before.wall_s);
  }
  return 0;
}
