// `atlas mesh`: one scan file through the meshing pipeline (DESIGN.md, "The
// pipeline, one scan"), offline: the final mesh as binary PLY in the sensor
// frame, optionally the full-resolution mesh (so an outside tool can check the
// error bound against the points it kept) and the statistics and stage report.
//
// Usage errors as in `atlas simulate` (tools/options.hpp): a number that does
// not parse is rejected at parse time, ranges by the pipeline's own
// validateMeshingParams, whose field names ("decimation.max_error_m") are
// mapped back to the flag that set them; both exit with 2 and name the flag.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "command.hpp"
#include "options.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/meshing/point_io.hpp"
#include "ta/meshing/sidecar.hpp"

namespace ta::tools {
namespace {

// A sidecar is a few hundred bytes; anything near this is not one.
constexpr std::uintmax_t kMaxSidecarBytes = std::uintmax_t{1} << 20;

struct MeshOptions {
  std::filesystem::path scan_path;
  std::optional<std::filesystem::path> sidecar_path;
  std::filesystem::path output_path;
  std::optional<std::filesystem::path> full_res_path;
  std::optional<std::filesystem::path> stats_path;
  MeshingParams params;
};

struct MeshCommand {
  MeshOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
  CLI::Option* scan_arg = nullptr;
  CLI::Option* output_flag = nullptr;
};

// Usage CLI11 cannot check with our exit code: stray arguments and the two
// required paths.
Status finishUsage(const MeshCommand& cmd) {
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("mesh",
                          "unexpected argument '" + cmd.app->remaining().front() + "' (see atlas mesh --help)");
  }
  if (cmd.scan_arg->count() == 0 || cmd.options.scan_path.empty()) {
    return Error::invalid("mesh", "required: the scan file (SCAN.ply, .xyz, .csv or .txt)");
  }
  if (cmd.output_flag->count() == 0 || cmd.options.output_path.empty()) {
    return Error::invalid("-o", "required: the file to write the final mesh into");
  }
  return {};
}

Result<Scan> loadScan(const MeshOptions& options) {
  Scan scan;
  // Without a sidecar the scan is its own site frame: identity pose and the
  // default sensor (scan.hpp: 50 m range, 0.5 m mast, 40 deg field of view).
  scan.meta.T_WS = Pose::identity();
  if (options.sidecar_path) {
    TA_ASSIGN_OR_RETURN(const std::string json, readFileBytes(*options.sidecar_path, kMaxSidecarBytes));
    Result<ScanMeta> meta = parseSidecar(json);
    if (!meta.ok()) {
      // Say which file, keeping the field ("pose.q").
      Error error = std::move(meta).takeError();
      error.where = options.sidecar_path->string() + ": " + error.where;
      return error;
    }
    scan.meta = std::move(meta).value();
  }
  TA_ASSIGN_OR_RETURN(scan.cloud, readPointFile(options.scan_path));
  return scan;
}

void printSummary(const MeshOptions& options, const MeshedScan& meshed) {
  const DecimationReport& d = meshed.report.decimation;
  std::printf("%s: %zu points -> %zu vertices, %zu triangles -> %zu vertices, %zu triangles\n",
              options.scan_path.string().c_str(), meshed.report.triangulation.input_points, d.vertices_before,
              d.triangles_before, d.vertices_after, d.triangles_after);
  std::printf("achieved ratio %.2f %% (target %.2f %%)%s; measured max error %.2f mm (bound %.2f mm)\n",
              100.0 * d.achieved_ratio, 100.0 * options.params.decimation.target_ratio,
              d.stopped_by_bound ? ", stopped by the bound" : "", 1000.0 * d.measured_max_error_m,
              1000.0 * d.bound_m);
  std::printf("total %.3f s\n", meshed.report.total_seconds);
}

// Checks, reads, meshes, writes; returns the process exit code. Nothing is
// written unless meshing succeeded, and each file is replaced atomically.
int runMesh(const MeshOptions& options, const FlagTable& flags) {
  if (Status st = validateMeshingParams(options.params); !st.ok()) return reportError(onFlag(flags, st.error()));
  Result<Scan> scan = loadScan(options);
  if (!scan.ok()) return reportError(scan.error());
  Result<MeshedScan> meshed = meshScan(*scan, options.params);
  if (!meshed.ok()) return reportError(onFlag(flags, meshed.error()));

  if (Status st = writeFileBytes(options.output_path, writeMeshPly(meshed->mesh)); !st.ok()) {
    return reportError(st.error());
  }
  if (options.full_res_path) {
    if (Status st = writeFileBytes(*options.full_res_path, writeMeshPly(meshed->full_resolution)); !st.ok()) {
      return reportError(st.error());
    }
  }
  if (options.stats_path) {
    if (Status st = writeFileBytes(*options.stats_path, meshingReportJson(*meshed)); !st.ok()) {
      return reportError(st.error());
    }
  }
  printSummary(options, *meshed);
  return 0;
}

}  // namespace

void addMeshCommand(CLI::App& root, CommandRunner& runner) {
  // CLI11 writes into the options during parse and the runner reads them
  // after, so both lambdas share ownership.
  auto cmd = std::make_shared<MeshCommand>();
  MeshOptions& o = cmd->options;
  MeshingParams& p = o.params;
  CLI::App* app = root.add_subcommand(
      "mesh",
      "Mesh one scan: angular Delaunay, shadow filter, decimation that keeps every retained point within "
      "--max-error-m of the final mesh, statistics. Writes the final mesh as binary PLY in the sensor frame; "
      "without --sidecar the pose is the identity and the sensor defaults apply.");
  cmd->app = app;
  app->allow_extras();  // so that stray arguments get exit code 2 like every other usage error

  cmd->scan_arg =
      app->add_option("scan", o.scan_path, "Point file in the sensor frame, .ply, .xyz, .csv or .txt (required)")->type_name("SCAN");
  app->add_option("--sidecar", o.sidecar_path, "Sidecar JSON with the pose and sensor")->type_name("S.json");
  cmd->output_flag =
      app->add_option("-o,--output", o.output_path, "Final mesh, binary PLY, sensor frame (required)")
          ->type_name("MESH.ply");
  app->add_option("--full-res", o.full_res_path,
                  "Also write the full-resolution mesh (after the shadow filter, before decimation)")
      ->type_name("FULL.ply");
  app->add_option("--stats", o.stats_path, "Also write the statistics and stage report as JSON")
      ->type_name("STATS.json");

  addNumber(*app, cmd->flags, "--target-ratio", "decimation.target_ratio",
            p.decimation.target_ratio, "Fraction of the vertices to remove, [0, 1)");
  addNumber(*app, cmd->flags, "--max-error-m", "decimation.max_error_m", p.decimation.max_error_m,
            "The bound: every retained point within this distance of the final mesh, m");
  addNumber(*app, cmd->flags, "--max-range-m", "crop.max_range_m", p.crop.max_range_m,
            "Drop points farther than this, m (the sensor's max_range_m wins when smaller)");
  addNumber(*app, cmd->flags, "--max-range-jump", "shadow.max_range_jump", p.shadow.max_range_jump,
            "Shadow filter: range jump over range times angular size");
  addNumber(*app, cmd->flags, "--max-incidence-deg", "shadow.max_incidence_deg",
            p.shadow.max_incidence_deg,
            "Shadow filter: largest angle between a triangle's normal and the sensor ray, deg");
  addNumber(*app, cmd->flags, "--max-edge-factor", "shadow.max_edge_factor",
            p.shadow.max_edge_factor,
            "Shadow filter: longest angular edge over the scan's typical angular spacing");
  addNumber(*app, cmd->flags, "--slope-bin-deg", "statistics.slope_bin_deg",
            p.statistics.slope_bin_deg, "Slope histogram bin width, deg; must divide 90");
  addNumber(*app, cmd->flags, "--effective-range-drop", "statistics.effective_range_drop",
            p.statistics.effective_range_drop,
            "Farthest retained points set aside for effective_range_m");

  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runMesh(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
