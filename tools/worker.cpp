// `atlas worker --db ATLAS`: a meshing process of the atlas's queue and
// nothing else, beside a running atlasd (`--mesh-workers 0` leaves all the
// meshing to workers) or other workers. Each of --threads runs the one
// ingest loop (storage::runIngestWorker) that atlasd's meshing pool and
// `atlas ingest` run: claim under a lease (renewed while the scan meshes),
// mesh, store while the claim holds. A worker killed mid-scan loses that scan
// to the others once its lease (--lease-s) ends.
//
// SIGTERM or SIGINT stops the claims; each thread finishes the scan it holds
// (nothing half-done counts against the scan's attempts), then it exits 0.
// stdout gets one line a scan, as atlasd logs it: "claimed", "stored",
// "failed", and "error" when the atlas refuses a write.

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "command.hpp"
#include "ta/cli/meshing_options.hpp"
#include "ta/core/time.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

namespace ta::tools {
namespace {

struct WorkerOptions {
  std::string db;
  unsigned threads = 0;  // 0: one per core
  storage::IngestParams params;
};

struct WorkerCommand {
  WorkerOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
};

Status finishUsage(const WorkerCommand& cmd) {
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("worker", "unexpected argument '" + cmd.app->remaining().front() +
                                        "' (see atlas worker --help)");
  }
  if (cmd.options.db.empty()) return Error::invalid("--db", "required: the atlas file");
  if (cmd.options.threads > 256) return Error::invalid("--threads", "at most 256");
  return {};
}

// Whole lines, stamped as atlasd stamps its log, flushed at once: a test
// that kills the worker right after "claimed" knows the claim committed.
class Log {
 public:
  template <typename... Args>
  void line(const char* level, const char* format, Args... args) {
    std::lock_guard lock(mu_);
    std::printf("%s %s ", formatRfc3339(nowMs()).c_str(), level);
    std::printf(format, args...);
    std::printf("\n");
    std::fflush(stdout);
  }

 private:
  std::mutex mu_;
};

int runWorker(const WorkerOptions& o, const FlagTable& flags) {
  if (auto st = storage::validateIngestParams(o.params); !st.ok())
    return reportError(onFlag(flags, st.error()));
  // SIGTERM and SIGINT are taken by sigwait below, not by a handler: every
  // thread started after this inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  // A worker meshes an atlas's queue; it never makes one.
  if (!storage::Atlas::exists(o.db)) {
    return reportError(Error::notFound(
        "--db", "no atlas at " + o.db + " (atlasd or atlas ingest makes one; a worker does not)"));
  }
  auto opened = storage::Atlas::open(o.db, {.create = false});
  if (!opened.ok()) return reportError(opened.error());
  storage::Atlas& atlas = **opened;
  Log log;
  // Safe beside live workers: only claims no process holds come back.
  auto recovered = atlas.recoverInterrupted(o.params.max_attempts);
  if (!recovered.ok()) return reportError(recovered.error());
  const unsigned n = o.threads ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  log.line("info", "worker atlas=%s pid=%d threads=%u lease_s=%.1f recovered=%zu", o.db.c_str(),
           static_cast<int>(getpid()), n, o.params.lease_s, *recovered);

  std::mutex mu;
  std::condition_variable wake;
  bool stopping = false;  // under mu
  storage::IngestWorkerHooks hooks;
  hooks.keep_claiming = [&] {
    std::lock_guard lock(mu);
    return !stopping;
  };
  hooks.on_claimed = [&](const storage::ClaimedScan& c) {
    log.line("info", "claimed scan=%s attempt=%d points=%zu", c.scan.meta.scan_id.str().c_str(),
             c.attempts, c.scan.cloud.size());
  };
  hooks.on_outcome = [&](const storage::ProcessOutcome& out, double seconds) {
    if (out.submap) {
      const auto& d = out.report.decimation;
      log.line("info",
               "stored scan=%s submap=%lld vertices=%zu->%zu ratio=%.3f max_error_m=%.4f ms=%.0f",
               out.scan_id.str().c_str(), static_cast<long long>(out.submap->id.value),
               d.vertices_before, d.vertices_after, d.achieved_ratio, d.measured_max_error_m,
               seconds * 1e3);
    } else if (out.failure) {
      log.line("warn", "failed scan=%s reason=%s", out.scan_id.str().c_str(),
               out.failure->message().c_str());
    }
  };
  hooks.on_error = [&](const Error& error) {
    // The atlas is busy or failing, or a claim was lost (its lease ended
    // while this process stalled): back off a second rather than spin.
    log.line("error", "ingest: %s", error.message().c_str());
    std::unique_lock lock(mu);
    wake.wait_for(lock, std::chrono::seconds(1), [&] { return stopping; });
    return true;
  };
  hooks.on_empty = [&] {
    // Pushes land in another process: look again shortly (the look is a
    // read; only a claim takes the write lock).
    std::unique_lock lock(mu);
    wake.wait_for(lock, std::chrono::milliseconds(250), [&] { return stopping; });
    return true;
  };
  std::vector<std::thread> workers;
  for (unsigned i = 0; i < n; ++i)
    workers.emplace_back([&] { storage::runIngestWorker(atlas, o.params, hooks); });

  int signal = 0;
  while (sigwait(&stop_signals, &signal) != 0) {
  }
  log.line("info", "stopping on %s: finishing the scans in hand",
           signal == SIGINT ? "SIGINT" : "SIGTERM");
  {
    std::lock_guard lock(mu);
    stopping = true;
  }
  wake.notify_all();
  for (auto& t : workers) t.join();
  log.line("info", "stopped");
  return 0;
}

}  // namespace

void addWorkerCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<WorkerCommand>();
  WorkerOptions& o = cmd->options;
  CLI::App* app = root.add_subcommand(
      "worker",
      "Mesh the atlas's queued scans until SIGTERM or SIGINT, beside a running atlasd "
      "(`atlasd --mesh-workers 0` leaves it all to workers) or other workers: each scan is "
      "claimed under a lease renewed while it meshes, and stored only while the claim holds, so "
      "a worker that dies loses its scan to another once the lease ends and every scan is stored "
      "once.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("--db", o.db, "The atlas file (required; it must exist)")->type_name("ATLAS");
  addNumber(*app, cmd->flags, "--threads", "threads", o.threads,
            "Meshing threads; 0 = one per core");
  cli::addIngestOptions(*app, cmd->flags, o.params);
  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runWorker(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
