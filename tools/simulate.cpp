// `atlas simulate`: writes simulated scans of the Mars emulation site (a
// campaign of sampled poses, or one scan from a given pose), their manifest
// and optionally the site's coarse DEM and class map. See ta/sim/*.hpp.
//
// Option values are checked in two places, each once: a validator on every
// numeric option rejects text that is not a number of its type at parse time;
// ranges are checked by the simulator's own validate* functions, whose field
// names ("lidar.noise_sigma_m") are mapped back to the flag that set them.
// Both kinds of error exit with 2 and name the option.

#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "command.hpp"
#include "ta/cli/options.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/dem.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace ta::tools {
namespace {

struct SimulateOptions {
  std::filesystem::path out_dir;
  sim::SiteParams site;
  sim::CampaignParams campaign;  // campaign.poses: one pose in the single-scan mode
  bool dem = false;
  double dem_cell_m = 1.0;
};

// The parser's state: values, the flag table, and what is needed to check
// usage once parsing is done.
struct SimulateCommand {
  SimulateOptions options;
  std::string at;  // "X,Y,YAW_DEG" as typed, or empty
  FlagTable flags;
  CLI::Option* campaign_flag = nullptr;
  CLI::Option* out_flag = nullptr;
  CLI::App* app = nullptr;
};

// "X,Y,YAW_DEG": a rover pose in W (metres) and heading (degrees from east).
Result<sim::RoverPose2d> parseAt(const std::string& text) {
  std::vector<std::string_view> parts;
  for (std::size_t start = 0;;) {
    const std::size_t comma = text.find(',', start);
    parts.emplace_back(text.data() + start,
                       (comma == std::string::npos ? text.size() : comma) - start);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() != 3) {
    return Error::invalid("--at",
                          "expected X,Y,YAW_DEG (metres, metres, degrees), got '" + text + "'");
  }
  double values[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    const std::string_view part = parts[static_cast<std::size_t>(k)];
    const auto [ptr, ec] = std::from_chars(part.data(), part.data() + part.size(), values[k]);
    if (part.empty() || ec != std::errc() || ptr != part.data() + part.size() ||
        !std::isfinite(values[k])) {
      return Error::invalid("--at",
                            "'" + std::string(part) + "' in '" + text + "' is not a number");
    }
  }
  return sim::RoverPose2d{values[0], values[1], values[2]};
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Usage that CLI11 cannot check by itself, once parsing is done: stray
// arguments, the required --out (checked here so that it exits with 2), and
// --at, which replaces the campaign by one given pose.
Status finishUsage(SimulateCommand& cmd) {
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("simulate", "unexpected argument '" + cmd.app->remaining().front() +
                                          "' (see atlas simulate --help)");
  }
  if (cmd.out_flag->count() == 0 || cmd.options.out_dir.empty()) {
    return Error::invalid("--out", "required: the folder to write the scans into");
  }
  if (!cmd.at.empty()) {
    if (cmd.campaign_flag->count() > 0) {
      return Error::invalid("--at", "scans one given pose; it cannot be combined with --campaign");
    }
    TA_ASSIGN_OR_RETURN(const sim::RoverPose2d pose, parseAt(cmd.at));
    cmd.options.campaign.poses = {pose};
  }
  return {};
}

// Checks the values, builds the site, writes the DEM (first: it is cheap and
// its errors should not wait for the scans), then the scans and manifest.
// Errors name the flag (`flags`); exit codes as command.hpp.
int runSimulate(const SimulateOptions& o, const FlagTable& flags) {
  if (auto st = sim::validateSiteParams(o.site); !st.ok())
    return reportError(onFlag(flags, st.error()));
  if (auto st = sim::validateCampaignParams(o.campaign); !st.ok())
    return reportError(onFlag(flags, st.error()));

  const auto start = std::chrono::steady_clock::now();
  auto site = sim::Site::build(o.site);
  if (!site.ok()) return reportError(onFlag(flags, site.error()));

  if (!o.campaign.poses.empty()) {
    // A given pose is scanned as it is; say when a campaign would refuse it.
    auto placed = sim::placeRover(*site, o.campaign.poses.front(), o.campaign.lidar);
    if (!placed.ok()) return reportError(Error::invalid("--at", placed.error().detail));
    if (auto st = sim::checkCampaignPose(*site, *placed, 0.0); !st.ok()) {
      const sim::RoverPose2d& p = o.campaign.poses.front();
      std::fprintf(stderr, "atlas: note: --at %g,%g,%g: %s (scanned anyway)\n", p.x_m, p.y_m,
                   p.yaw_deg, st.error().detail.c_str());
    }
  }
  if (o.dem) {
    if (auto st = sim::writeDem(*site, o.dem_cell_m, o.out_dir); !st.ok())
      return reportError(onFlag(flags, st.error()));
  }

  // One line per scan on a terminal; in a log, a line about every tenth.
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  const sim::CampaignProgress progress = [tty](const sim::CampaignScanRecord& r,
                                               std::size_t total) {
    const std::size_t every = tty ? 1 : std::max<std::size_t>(1, total / 10);
    if ((r.index + 1) % every != 0 && r.index + 1 != total) return;
    const char* label = r.meta.truth ? terrainClassName(r.meta.truth->terrain_class) : "?";
    std::fprintf(stderr, "scan %zu/%zu  %-9s %7zu points  at (%.2f, %.2f) yaw %.1f deg\n",
                 r.index + 1, total, label, r.point_count, r.pose.x_m, r.pose.y_m, r.pose.yaw_deg);
  };
  auto report = sim::runCampaign(*site, o.campaign, o.out_dir, progress);
  if (!report.ok()) return reportError(onFlag(flags, report.error()));

  std::size_t points = 0;
  std::size_t per_class[kTerrainClassCount] = {0, 0, 0};
  for (const auto& r : report->scans) {
    points += r.point_count;
    if (r.meta.truth) ++per_class[static_cast<int>(r.meta.truth->terrain_class)];
  }
  std::printf(
      "wrote %zu scan%s (%zu points; flat %zu, hill %zu, obstacles %zu) and %s%s to %s in %.1f s\n",
      report->scans.size(), report->scans.size() == 1 ? "" : "s", points, per_class[0],
      per_class[1], per_class[2], report->manifest_file.c_str(),
      o.dem ? " + dem.asc, classes.asc, classes.json" : "", o.out_dir.string().c_str(),
      secondsSince(start));
  return 0;
}

}  // namespace

void addSimulateCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<SimulateCommand>();
  SimulateOptions& o = cmd->options;
  o.campaign.lidar.threads = 0;  // the command uses every core by default
  CLI::App* app =
      root.add_subcommand("simulate",
                          "Simulate LIDAR scans of the 60 m x 30 m Mars emulation site: a campaign "
                          "of N scans from sampled rover "
                          "poses (default), or one scan with --at. Writes scan_NNN.ply (binary, "
                          "sensor frame), scan_NNN.json "
                          "(sidecar with ground truth) and manifest.json; with --dem also dem.asc, "
                          "classes.asc, classes.json. "
                          "The same options give byte-identical files, whatever --threads is.");
  cmd->app = app;
  app->allow_extras();  // so that stray arguments get exit code 2 like every other usage error

  cmd->out_flag =
      app->add_option("--out", o.out_dir, "Folder to write into, created if missing (required)")
          ->type_name("DIR");
  addNumber(*app, cmd->flags, "--seed", "site.seed", o.site.seed,
            "Site and scan seed: terrain, rocks, poses, noise, scan ids");
  cmd->campaign_flag = addNumber(*app, cmd->flags, "--campaign,--scan-count", "campaign.scan_count",
                                 o.campaign.scan_count,
                                 "Scans to write from sampled poses, balanced flat/hill/obstacles; "
                                 "a bare --campaign means 91")
                           ->expected(0, 1);
  app->add_option("--at", cmd->at,
                  "One scan from this rover pose instead of a campaign (written as scan_000)")
      ->type_name("X,Y,YAW_DEG");
  // --rover-id, the spelling this flag had first, stays an alias.
  app->add_option("--rover_id,--rover-id", o.campaign.rover_id,
                  "Rover id written into every sidecar [campaign.rover_id]")
      ->capture_default_str();
  cmd->flags.emplace_back("campaign.rover_id", "--rover_id");
  app->add_flag("--dem", o.dem, "Also write the coarse DEM and the ground-truth class grid");
  addNumber(*app, cmd->flags, "--dem-cell-m", "dem.cell_m", o.dem_cell_m, "DEM cell size, m");

  sim::LidarParams& l = o.campaign.lidar;
  addNumber(*app, cmd->flags, "--points,--target-points", "lidar.target_points", l.target_points,
            "Returned points wanted per scan");
  app->add_flag("--pan", l.pan, "360 deg pan instead of the 40 x 40 deg raster");
  addNumber(*app, cmd->flags, "--hfov-deg", "lidar.hfov_deg", l.hfov_deg,
            "Horizontal field of view, deg (ignored with --pan)");
  addNumber(*app, cmd->flags, "--vfov-deg", "lidar.vfov_deg", l.vfov_deg,
            "Vertical field of view, deg");
  addNumber(*app, cmd->flags, "--pitch-deg,--sensor-pitch-deg", "lidar.sensor_pitch_deg",
            l.sensor_pitch_deg,
            "Sensor boresight elevation relative to the rover, deg (negative looks down)");
  addNumber(*app, cmd->flags, "--mast-height-m", "lidar.mast_height_m", l.mast_height_m,
            "Sensor height above the ground, m");
  addNumber(*app, cmd->flags, "--noise-m,--noise-sigma-m", "lidar.noise_sigma_m", l.noise_sigma_m,
            "Gaussian range noise, 1 sigma, m");
  addNumber(*app, cmd->flags, "--max-range-m", "lidar.max_range_m", l.max_range_m,
            "Returns beyond this range are dropped, m");
  addNumber(*app, cmd->flags, "--threads", "lidar.threads", l.threads,
            "Worker threads, 0 = all cores (output does not change)");

  sim::SiteParams& s = o.site;
  addNumber(*app, cmd->flags, "--roughness-m", "site.roughness_m", s.roughness_m,
            "Amplitude of the ground's fractal noise, m");
  addNumber(*app, cmd->flags, "--rock-k-flat,--flat-rock-k", "site.flat_rock_k", s.flat_rock_k,
            "Golombek-Rapp rock coverage k of the flat zone and the hill");
  addNumber(*app, cmd->flags, "--rock-k-field,--field-rock-k", "site.field_rock_k", s.field_rock_k,
            "Golombek-Rapp rock coverage k of the rock field (x >= 40 m)");
  addNumber(*app, cmd->flags, "--hill-height-m", "site.hill_height_m", s.hill_height_m,
            "Hill crest above the ground, m");

  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runSimulate(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
