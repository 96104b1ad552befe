// `atlas compact --db ATLAS [--dry-run] [--older-than D --target-ratio R]
// [--raw-retention D] [--supersede] [--prove-one-way]`: the compaction of ta/storage/compact.hpp
// (rules there). stdout gets one line per change as it is committed
// ("redecimate-raw submap 3 scan ...: 1204 -> 611 vertices ... (48213 ->
// 25110 bytes)"), then a summary; a progress bar goes to stderr on a terminal.
// --dry-run opens the atlas read-only and prints the same lines and the
// bytes a real run would save, changing nothing.

#include "ta/storage/compact.hpp"

#include <charconv>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "command.hpp"
#include "progress.hpp"
#include "ta/cli/options.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct CompactOptions {
  std::string db;
  bool dry_run = false;
  std::string older_than;     // a duration, empty: no re-decimation
  std::string raw_retention;  // a duration, empty: keep raw scans
  bool no_vacuum = false;
  storage::CompactParams params;
};

struct CompactCommand {
  CompactOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
  CLI::Option* target_ratio = nullptr;
};

// "30d", "12h", "45m", "90s", "1500ms" or "0": a whole number and a unit.
Result<std::int64_t> parseDurationMs(const std::string& text, const std::string& flag) {
  const auto bad = [&] {
    return Error::invalid(
        flag, "'" + text + "' is not a duration (a whole number and d, h, m, s or ms, e.g. 30d)");
  };
  if (text == "0") return std::int64_t{0};
  std::size_t digits = 0;
  while (digits < text.size() && text[digits] >= '0' && text[digits] <= '9') ++digits;
  if (digits == 0 || digits > 12) return bad();
  std::int64_t n = 0;
  std::from_chars(text.data(), text.data() + digits, n);
  const std::string unit = text.substr(digits);
  std::int64_t scale = 0;
  if (unit == "ms")
    scale = 1;
  else if (unit == "s")
    scale = 1000;
  else if (unit == "m")
    scale = 60'000;
  else if (unit == "h")
    scale = 3'600'000;
  else if (unit == "d")
    scale = 86'400'000;
  else
    return bad();
  return n * scale;
}

Status finishUsage(CompactCommand& cmd) {
  CompactOptions& o = cmd.options;
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("compact", "unexpected argument '" + cmd.app->remaining().front() +
                                         "' (see atlas compact --help)");
  }
  if (o.db.empty()) return Error::invalid("--db", "required: the atlas file");
  if (!o.older_than.empty()) {
    TA_ASSIGN_OR_RETURN(const std::int64_t ms, parseDurationMs(o.older_than, "--older-than"));
    o.params.older_than_ms = ms;
  } else if (cmd.target_ratio->count() > 0) {
    return Error::invalid("--target-ratio", "needs --older-than: which submaps to re-decimate");
  }
  if (!o.raw_retention.empty()) {
    TA_ASSIGN_OR_RETURN(const std::int64_t ms, parseDurationMs(o.raw_retention, "--raw-retention"));
    o.params.raw_retention_ms = ms;
  }
  o.params.dry_run = o.dry_run;
  o.params.vacuum = !o.no_vacuum;
  auto st = storage::validateCompactParams(o.params);
  if (!st.ok()) return onFlag(cmd.flags, st.error());
  return {};
}

std::string describe(const storage::CompactItem& item) {
  std::string line = storage::compactActionName(item.action);
  if (item.submap) line += " submap " + std::to_string(item.submap->value);
  if (item.scan_id) line += " scan " + item.scan_id->str();
  if (item.skipped) line += " skipped";
  if (!item.detail.empty()) line += ": " + item.detail;
  line += " (" + std::to_string(item.bytes_before) + " -> " + std::to_string(item.bytes_after) +
          " bytes)";
  return line;
}

int runCompact(const CompactOptions& o) {
  auto opened = storage::Atlas::open(o.db, {.create = false, .read_only = o.dry_run});
  if (!opened.ok()) return reportError(opened.error());
  std::unique_ptr<Progress> progress;
  std::size_t done = 0, skipped = 0;
  auto summary = storage::compactAtlas(
      **opened, o.params,
      [&](std::size_t n, std::size_t total, const storage::CompactItem* finished) {
        if (!progress) progress = std::make_unique<Progress>("changes", total);
        if (finished) {
          // Whole lines, flushed: a reader (or a test that kills us) sees only
          // what is committed.
          std::printf("%s%s\n", o.dry_run ? "would " : "", describe(*finished).c_str());
          std::fflush(stdout);
          (finished->skipped ? skipped : done) += 1;
        }
        progress->update(n);
      });
  progress.reset();
  if (!summary.ok()) return reportError(summary.error());
  std::printf("%s %s: %zu change%s%s, %zu skipped; %lld -> %lld bytes (%s %lld bytes)\n",
              o.dry_run ? "dry run of" : "compacted", o.db.c_str(), done, done == 1 ? "" : "s",
              o.dry_run ? " planned" : "", skipped,
              static_cast<long long>(summary->file_bytes_before),
              static_cast<long long>(summary->file_bytes_after), o.dry_run ? "would save" : "saved",
              static_cast<long long>(summary->bytes_saved));
  std::fflush(stdout);
  return 0;
}

}  // namespace

void addCompactCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<CompactCommand>();
  CompactOptions& o = cmd->options;
  CLI::App* app = root.add_subcommand(
      "compact",
      "Compact an atlas: delete submaps superseded by newer scans of the same place (--supersede), "
      "re-decimate "
      "submaps older than --older-than to --target-ratio under their own error bound (from the raw "
      "scan when kept, "
      "else from the stored mesh with the error already spent accounted for), drop raw scans past "
      "--raw-retention, rebuild the spatial index if it disagrees, VACUUM. Each submap is "
      "rewritten in its own "
      "transaction. --prove-one-way gives one-way-only submaps direction (b) of the bound from "
      "their raw scans."
      " --dry-run changes nothing and prints what would change and the bytes saved.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("--db", o.db, "The atlas file (required)")->type_name("ATLAS");
  app->add_flag("--dry-run", o.dry_run, "Plan and compute, print, change nothing");
  app->add_option("--older-than", o.older_than,
                  "Re-decimate submaps stored at least this long ago (e.g. 30d, 12h, 0 for all)")
      ->type_name("DURATION");
  cmd->target_ratio =
      addNumber(*app, cmd->flags, "--target-ratio", "target_ratio", o.params.target_ratio,
                "Decimation target of re-decimated submaps, [0, 1); only raised, never lowered");
  app->add_option("--raw-retention", o.raw_retention,
                  "Drop the raw points of done scans received longer ago than this (e.g. 90d)")
      ->type_name("DURATION");
  app->add_flag(
      "--supersede", o.params.supersede,
      "Delete submaps superseded by a later scan of the same rover and place (xy box IoU >= "
      "--supersede-iou)");
  addNumber(*app, cmd->flags, "--supersede-iou", "supersede_iou", o.params.supersede_iou,
            "Box overlap (intersection over union) that makes a later scan supersede, (0, 1]");
  addNumber(*app, cmd->flags, "--quantization-share", "quantization_share",
            o.params.quantization_share,
            "Share of the error budget left to Draco quantization, (0, 0.5]");
  addNumber(*app, cmd->flags, "--min-budget-m", "min_budget_m", o.params.min_budget_m,
            "Unspent error a mesh-only re-decimation needs, m");
  app->add_flag("--prove-one-way", o.params.prove_one_way,
                "Prove direction (b) of the bound for one-way-only submaps (surface_error_m "
                "unknown; atlas check lists them) from their kept raw scans; their meshes stay");
  app->add_flag("--no-vacuum", o.no_vacuum, "Skip the final VACUUM");
  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runCompact(cmd->options); });
  });
}

}  // namespace ta::tools
