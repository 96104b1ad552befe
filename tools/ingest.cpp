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
//
// With --topic, each PATH is a ROS 2 bag (ta/bag/bag_scans.hpp): every
// PointCloud2 on the topic is a scan, placed by --pose-topic or --tf and
// --map-to-site; a cloud whose pose is refused (no pose within 0.5 s on each
// side) is reported ("refused ...") and makes the run exit 1, the others are
// ingested all the same.

#include "ta/storage/ingest.hpp"

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "progress.hpp"
#include "scan_files.hpp"
#include "ta/bag/bag_files.hpp"
#include "ta/bag/bag_scans.hpp"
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
  // ROS 2 bags: PATHs are bags when a topic is given.
  bag::BagScanOptions bag;
  std::string tf;           // MAP[:FRAME]
  std::string map_to_site;  // X,Y,Z,QW,QX,QY,QZ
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
  const IngestOptions& o = cmd.options;
  if (o.bag.topic.empty()) {
    if (!o.bag.pose_topic.empty() || !o.tf.empty() || !o.map_to_site.empty())
      return Error::invalid("--topic", "required with --pose-topic, --tf or --map-to-site");
    return {};
  }
  if (o.bag.pose_topic.empty() == o.tf.empty())
    return Error::invalid("--pose-topic", "a bag needs one pose source: --pose-topic or --tf");
  return {};
}

// "MAP" or "MAP:FRAME" into the options' tf frames.
Status parseTf(const std::string& text, bag::BagScanOptions& o) {
  const auto colon = text.find(':');
  o.tf_map = text.substr(0, colon);
  o.tf_frame = colon == std::string::npos ? std::string() : text.substr(colon + 1);
  if (o.tf_map.empty() || (colon != std::string::npos && o.tf_frame.empty()))
    return Error::invalid("--tf", "'" + text + "' is not MAP or MAP:FRAME");
  return {};
}

// "X,Y,Z,QW,QX,QY,QZ": T_site_map. A quaternion within 1e-3 of unit (as
// typed, rounded) is normalized; farther is refused.
Status parseMapToSite(const std::string& text, bag::BagScanOptions& o) {
  double v[7];
  std::size_t pos = 0;
  for (int i = 0; i < 7; ++i) {
    const std::size_t end = i < 6 ? text.find(',', pos) : text.size();
    if (end == std::string::npos) break;
    const char* first = text.data() + pos;
    const auto [ptr, ec] = std::from_chars(first, text.data() + end, v[i]);
    if (ec != std::errc() || ptr != text.data() + end || !std::isfinite(v[i])) {
      return Error::invalid("--map-to-site",
                            "'" + text + "': value " + std::to_string(i + 1) + " is not a number");
    }
    pos = end + 1;
    if (i == 6) {
      Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1.0) > 1e-3) {
        return Error::invalid("--map-to-site", "QW,QX,QY,QZ is not a unit quaternion (|q| = " +
                                                   std::to_string(q.norm()) + ")");
      }
      o.T_site_map.translation_m = {v[0], v[1], v[2]};
      o.T_site_map.rotation = q.normalized();
      o.has_map_to_site = true;
      return {};
    }
  }
  return Error::invalid("--map-to-site", "'" + text + "' is not X,Y,Z,QW,QX,QY,QZ (7 numbers)");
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
  const bool bags = !o.bag.topic.empty();
  bag::BagScanOptions bag_options = o.bag;
  if (bags) {
    if (!o.tf.empty()) {
      if (auto st = parseTf(o.tf, bag_options); !st.ok()) return reportError(st.error());
    }
    if (!o.map_to_site.empty()) {
      if (auto st = parseMapToSite(o.map_to_site, bag_options); !st.ok())
        return reportError(st.error());
    }
    if (auto st = bag::validateBagScanOptions(bag_options); !st.ok())
      return reportError(onFlag(flags, st.error()));
    for (const auto& path : o.paths) {
      if (!bag::looksLikeBag(path) && !std::filesystem::is_directory(path)) {
        return reportError(Error::invalid(path.string(),
                                          "not a ROS 2 bag (a folder with "
                                          "metadata.yaml, a .mcap or .db3 file)"));
      }
    }
  } else {
    for (const auto& path : o.paths) {
      if (bag::looksLikeBag(path)) {
        return reportError(Error::invalid(
            path.string(), "a ROS 2 bag: say which PointCloud2 topic to ingest with --topic"));
      }
    }
  }
  auto files =
      bags ? Result<std::vector<std::filesystem::path>>(std::vector<std::filesystem::path>{})
           : collectScanFiles(o.paths);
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
  std::size_t refused = 0;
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
    // A claim lost (this process stalled past its lease, and a worker
    // beside it took the scan): that scan is the other's; go on.
    if (error.code == ErrorCode::kConflict && error.where == "lease") {
      out.print("lost %s\n", error.detail.c_str());
      return true;
    }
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

  std::size_t already_queued = 0, total = files->size();
  auto enqueue = [&](Result<Scan> scan, const std::string& label) {
    auto queued = scan.ok() ? atlas.enqueueScan(*scan, nowMs())
                            : Result<storage::EnqueueOutcome>(scan.error());
    if (!queued.ok()) {
      ++unreadable;
      std::fprintf(stderr, "atlas: %s\n", queued.error().message().c_str());
    } else if (queued->inserted) {
      out.print("queued %s %s\n", scan->meta.scan_id.str().c_str(), label.c_str());
      wake.notify_one();
    } else if (queued->record.status == storage::ScanStatus::kQueued) {
      // Queued by an earlier run: already counted in the backlog.
      progress.setTotal(backlog->scans_queued + total - ++already_queued);
    } else {
      ++skipped;
      out.print("skipped %s %s (already %s)\n", scan->meta.scan_id.str().c_str(), label.c_str(),
                storage::scanStatusName(queued->record.status));
    }
    progress.update(processed + skipped + unreadable);
  };
  for (const auto& file : *files) enqueue(loadScanForIngest(file), file.string());
  std::optional<Error> bag_error;
  for (std::size_t i = 0; bags && i < o.paths.size() && !bag_error; ++i) {
    const auto& path = o.paths[i];
    auto read = bag::readBagScans(
        path, bag_options,
        [&](Scan&& scan) -> Status {
          progress.setTotal(backlog->scans_queued + ++total - already_queued);
          char label[64];
          std::snprintf(label, sizeof label, " at %lld ms",
                        static_cast<long long>(scan.meta.captured_at_ms));
          enqueue(std::move(scan), path.string() + " " + o.bag.topic + label);
          return {};
        },
        [&](const Error& e) {
          ++refused;
          out.print("refused %s\n", e.message().c_str());
        });
    if (!read.ok()) bag_error = read.error();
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
  if (bags)
    out.print("%zu cloud%s refused (no pose within 0.5 s on each side)\n", refused,
              refused == 1 ? "" : "s");
  if (bag_error) return reportError(*bag_error);
  if (!storage_errors.empty()) return reportError(storage_errors.front());
  return failed + unreadable + refused > 0 ? 1 : 0;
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
                          "are skipped, and a run that was interrupted resumes. With "
                          "--topic, each PATH is a ROS 2 bag (MCAP or sqlite3) whose "
                          "PointCloud2 messages on that topic are the scans.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("paths", o.paths, "Scan files or folders (required)")->type_name("PATH...");
  app->add_option("--db", o.db, "The atlas file (created if missing; required)")
      ->type_name("ATLAS");
  addNumber(*app, cmd->flags, "--threads", "threads", o.threads,
            "Meshing workers; 0 = one per core");
  cli::addIngestOptions(*app, cmd->flags, o.params);
  app->add_option(
         "--topic", o.bag.topic,
         "ROS 2 bags: the sensor_msgs/msg/PointCloud2 topic; each PATH is then a bag "
         "(a folder with metadata.yaml and .mcap or .db3 storage, or a bare .mcap or .db3)")
      ->type_name("TOPIC");
  app->add_option("--pose-topic", o.bag.pose_topic,
                  "Bags: the sensor's pose in the map frame (PoseStamped, "
                  "PoseWithCovarianceStamped or Odometry), interpolated at each cloud's stamp")
      ->type_name("TOPIC");
  app->add_option("--tf", o.tf,
                  "Bags, instead of --pose-topic: the /tf + /tf_static chain from MAP to FRAME "
                  "(default: each cloud's frame_id), interpolated at each cloud's stamp")
      ->type_name("MAP[:FRAME]");
  app->add_option("--map-to-site", o.map_to_site,
                  "Bags: the fixed transform of the map frame into the site frame "
                  "(default: the identity)")
      ->type_name("X,Y,Z,QW,QX,QY,QZ");
  cmd->flags.emplace_back("topic", "--topic");
  cmd->flags.emplace_back("pose_topic", "--pose-topic");
  cmd->flags.emplace_back("map_to_site", "--map-to-site");
  app->add_option("--rover-id", o.bag.rover_id, "Bags: the rover id of their scans")
      ->capture_default_str();
  cmd->flags.emplace_back("rover_id", "--rover-id");
  app->add_option("--sensor-model", o.bag.sensor.model, "Bags: the sensor model of their scans")
      ->capture_default_str();
  addNumber(*app, cmd->flags, "--hfov-deg", "sensor.hfov_deg", o.bag.sensor.hfov_deg,
            "Bags: the sensor's horizontal field of view (360 for a spinning lidar)");
  addNumber(*app, cmd->flags, "--vfov-deg", "sensor.vfov_deg", o.bag.sensor.vfov_deg,
            "Bags: the sensor's vertical field of view");
  addNumber(*app, cmd->flags, "--mast-height-m", "sensor.mast_height_m", o.bag.sensor.mast_height_m,
            "Bags: the sensor's height above the rover's ground");
  addNumber(*app, cmd->flags, "--sensor-max-range-m", "sensor.max_range_m",
            o.bag.sensor.max_range_m, "Bags: the sensor's own maximum range");
  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runIngest(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
