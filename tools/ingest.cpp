// `atlas ingest PATH... --db ATLAS`: scans from files (point file + sidecar
// or CSA .gt, or a folder of them such as a simulator campaign) through the meshing
// pipeline into the atlas, with the same orchestrator as the server
// (ta/storage/ingest.hpp). Each scan is first committed to the atlas's queue,
// then meshed by one of --threads workers and stored in its own transaction;
// an interrupted ingest resumes where it stopped when run again. A scan id
// already in the atlas is skipped.
//
// stdout gets one line per scan as it is committed ("queued <id> <file>",
// "stored <id> submap <n> ...", "skipped", "failed"), then a summary; a
// progress bar goes to stderr on a terminal.

#include "ta/storage/ingest.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "progress.hpp"
#include "scan_files.hpp"
#include "ta/cli/meshing_options.hpp"
#include "ta/cli/options.hpp"
#include "ta/core/time.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct IngestOptions {
  std::vector<std::filesystem::path> paths;
  std::string db;
  unsigned threads = 0;  // 0: one per core
  storage::IngestParams params;
};

struct IngestCommand {
  IngestOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
};

Status finishUsage(const IngestCommand& cmd) {
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("ingest", "unexpected argument '" + cmd.app->remaining().front() +
                                        "' (see atlas ingest --help)");
  }
  if (cmd.options.paths.empty())
    return Error::invalid("ingest", "required: at least one scan file or folder");
  if (cmd.options.db.empty()) return Error::invalid("--db", "required: the atlas file");
  if (cmd.options.threads > 256) return Error::invalid("--threads", "at most 256");
  return {};
}

// stdout lines from several threads, each whole and flushed at once so a
// reader (or a test that kills us) sees exactly what was committed.
class Lines {
 public:
  template <typename... Args>
  void print(const char* format, Args... args) {
    std::lock_guard lock(mu_);
    std::printf(format, args...);
    std::fflush(stdout);
  }

 private:
  std::mutex mu_;
};

int runIngest(const IngestOptions& o, const FlagTable& flags) {
  const auto start = std::chrono::steady_clock::now();
  if (auto st = storage::validateIngestParams(o.params); !st.ok())
    return reportError(onFlag(flags, st.error()));
  auto files = collectScanFiles(o.paths);
  if (!files.ok()) return reportError(files.error());
  auto opened = storage::Atlas::open(o.db);
  if (!opened.ok()) return reportError(opened.error());
  storage::Atlas& atlas = **opened;
  Lines out;

  auto recovered = atlas.recoverInterrupted(o.params.max_attempts);
  if (!recovered.ok()) return reportError(recovered.error());
  if (*recovered > 0)
    out.print("resuming %zu scan%s left processing by an interrupted run\n", *recovered,
              *recovered == 1 ? "" : "s");
  auto backlog = atlas.summary();
  if (!backlog.ok()) return reportError(backlog.error());

  Progress progress("scans", backlog->scans_queued + files->size());
  std::atomic<std::size_t> stored{0}, failed{0}, skipped{0}, unreadable{0}, processed{0};
  std::atomic<bool> producing{true};
  std::mutex mu;
  std::condition_variable wake;
  std::vector<Error> storage_errors;

  storage::IngestWorkerHooks hooks;
  hooks.keep_claiming = [] { return true; };
  hooks.on_outcome = [&](const storage::ProcessOutcome& r, double) {
    if (r.submap) {
      const auto& s = *r.submap;
      ++stored;
      // Both directions of the bound; the surface one unknown without the proof.
      char surface[48] = "one-way only";
      if (s.surface_error_m)
        std::snprintf(surface, sizeof surface, "%.2f mm", 1000.0 * *s.surface_error_m);
      out.print(
          "stored %s submap %lld %zu -> %zu vertices (%.1f %%), point error %.2f mm, surface "
          "error %s\n",
          r.scan_id.str().c_str(), static_cast<long long>(s.id.value), s.counts.vertices_full,
          s.counts.vertices, 100.0 * s.achieved_ratio, 1000.0 * s.point_error_m, surface);
    } else if (r.failure) {
      ++failed;
      out.print("failed %s %s\n", r.scan_id.str().c_str(), r.failure->message().c_str());
    }
    progress.update(++processed + skipped + unreadable);
  };
  hooks.on_error = [&](const Error& error) {
    // Busy or I/O: the scan went back to the queue (or failed after its
    // attempts); stop this worker rather than spin on a broken atlas.
    std::lock_guard lock(mu);
    storage_errors.push_back(error);
    return false;
  };
  hooks.on_empty = [&] {
    std::unique_lock lock(mu);
    if (!producing) return false;
    wake.wait_for(lock, std::chrono::milliseconds(50));
    return true;
  };
  auto worker = [&] { storage::runIngestWorker(atlas, o.params, hooks); };
  const unsigned n = o.threads ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> workers;
  for (unsigned i = 0; i < n; ++i) workers.emplace_back(worker);

  std::size_t already_queued = 0;
  for (const auto& file : *files) {
    auto scan = loadScanForIngest(file);
    auto queued = scan.ok() ? atlas.enqueueScan(*scan, nowMs())
                            : Result<storage::EnqueueOutcome>(scan.error());
    if (!queued.ok()) {
      ++unreadable;
      std::fprintf(stderr, "atlas: %s\n", queued.error().message().c_str());
    } else if (queued->inserted) {
      out.print("queued %s %s\n", scan->meta.scan_id.str().c_str(), file.string().c_str());
      wake.notify_one();
    } else if (queued->record.status == storage::ScanStatus::kQueued) {
      // Queued by an earlier run: already counted in the backlog.
      progress.setTotal(backlog->scans_queued + files->size() - ++already_queued);
    } else {
      ++skipped;
      out.print("skipped %s %s (already %s)\n", scan->meta.scan_id.str().c_str(),
                file.string().c_str(), storage::scanStatusName(queued->record.status));
    }
    progress.update(processed + skipped + unreadable);
  }
  {
    std::lock_guard lock(mu);
    producing = false;
  }
  wake.notify_all();
  for (auto& t : workers) t.join();

  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.print(
      "ingested into %s: %zu stored, %zu skipped (already there), %zu failed, %zu unreadable, in "
      "%.1f s\n",
      o.db.c_str(), stored.load(), skipped.load(), failed.load(), unreadable.load(), seconds);
  if (!storage_errors.empty()) return reportError(storage_errors.front());
  return failed + unreadable > 0 ? 1 : 0;
}

}  // namespace

void addIngestCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<IngestCommand>();
  IngestOptions& o = cmd->options;
  CLI::App* app =
      root.add_subcommand("ingest",
                          "Ingest scans into the atlas: each point file (PLY, XYZ "
                          ".xyz/.csv/.txt, PCD, LAS; recognised by its first bytes) "
                          "with its sidecar JSON beside it (same name, .json) or, as "
                          "the CSA dataset lays them out, its 4x4 pose T_WS (same "
                          "name, .gt), or every such scan in a folder (a simulator "
                          "campaign, a CSA dataset folder). Each scan is committed to the "
                          "atlas's queue, meshed with the error bound held, and stored "
                          "as a submap; scan ids already in the atlas "
                          "are skipped, and a run that was interrupted resumes.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("paths", o.paths, "Scan files or folders (required)")->type_name("PATH...");
  app->add_option("--db", o.db, "The atlas file (created if missing; required)")
      ->type_name("ATLAS");
  addNumber(*app, cmd->flags, "--threads", "threads", o.threads,
            "Meshing workers; 0 = one per core");
  cli::addIngestOptions(*app, cmd->flags, o.params);
  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runIngest(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
