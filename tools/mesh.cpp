// `atlas mesh`: one scan file through the meshing pipeline (DESIGN.md, "The
// pipeline, one scan"), offline: the final mesh as binary PLY in the sensor
// frame, optionally the full-resolution mesh (so an outside tool can check the
// error bound against the points it kept) and the statistics and stage report.
//
// Usage errors as in `atlas simulate` (tools/options.hpp): a number that does
// not parse is rejected at parse time, ranges by the pipeline's own
// validateMeshingParams, whose field names ("decimation.max_error_m") are
// mapped back to the flag that set them; both exit with 2 and name the flag.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "command.hpp"
#include "scan_files.hpp"
#include "ta/cli/meshing_options.hpp"
#include "ta/cli/options.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/report_json.hpp"
#include "ta/meshing/pipeline.hpp"

namespace ta::tools {
namespace {

struct MeshOptions {
  std::filesystem::path scan_path;
  std::optional<std::filesystem::path> sidecar_path;
  std::filesystem::path output_path;
  std::optional<std::filesystem::path> full_res_path;
  std::optional<std::filesystem::path> stats_path;
  meshing::MeshingParams params;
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
    return Error::invalid("mesh", "unexpected argument '" + cmd.app->remaining().front() +
                                      "' (see atlas mesh --help)");
  }
  if (cmd.scan_arg->count() == 0 || cmd.options.scan_path.empty()) {
    return Error::invalid("mesh",
                          "required: the scan file (SCAN.ply, .xyz, .csv, .txt, .pcd or .las)");
  }
  if (cmd.output_flag->count() == 0 || cmd.options.output_path.empty()) {
    return Error::invalid("-o", "required: the file to write the final mesh into");
  }
  return {};
}

void printSummary(const MeshOptions& options, const meshing::MeshedScan& meshed) {
  const meshing::DecimationReport& d = meshed.report.decimation;
  std::printf("%s: %zu points -> %zu vertices, %zu triangles -> %zu vertices, %zu triangles\n",
              options.scan_path.string().c_str(), meshed.report.triangulation.input_points,
              d.vertices_before, d.triangles_before, d.vertices_after, d.triangles_after);
  std::printf(
      "achieved ratio %.2f %% (target %.2f %%)%s; measured max error %.2f mm (bound %.2f mm)\n",
      100.0 * d.achieved_ratio, 100.0 * options.params.decimation.target_ratio,
      d.stopped_by_bound ? ", stopped by the bound" : "", 1000.0 * d.measured_max_error_m,
      1000.0 * d.bound_m);
  // Direction (b): meshScan leaves 0 without the proof (a proof always adds
  // a rounding margin, so a proven bound is never 0).
  if (d.surface_error_proven_m > 0) {
    std::printf(
        "surface error proven %.2f mm (attained %.2f mm), %zu triangle%s not proven within the "
        "bound\n",
        1000.0 * d.surface_error_proven_m, 1000.0 * d.surface_error_attained_m,
        d.surface_triangles_unproven, d.surface_triangles_unproven == 1 ? "" : "s");
  } else {
    std::printf("surface error not proven (one way only: --no-prove-surface)\n");
  }
  std::printf("total %.3f s\n", meshed.report.total_seconds);
}

// Checks, reads, meshes, writes; returns the process exit code. Nothing is
// written unless meshing succeeded, and each file is replaced atomically.
int runMesh(const MeshOptions& options, const FlagTable& flags) {
  if (Status st = meshing::validateMeshingParams(options.params); !st.ok())
    return reportError(onFlag(flags, st.error()));
  Result<Scan> scan = loadScanFiles(options.scan_path, options.sidecar_path);
  if (!scan.ok()) return reportError(scan.error());
  Result<meshing::MeshedScan> meshed = meshing::meshScan(*scan, options.params);
  if (!meshed.ok()) return reportError(onFlag(flags, meshed.error()));

  if (Status st = formats::writeFileBytes(options.output_path, formats::writeMeshPly(meshed->mesh));
      !st.ok()) {
    return reportError(st.error());
  }
  if (options.full_res_path) {
    if (Status st = formats::writeFileBytes(*options.full_res_path,
                                            formats::writeMeshPly(meshed->full_resolution));
        !st.ok()) {
      return reportError(st.error());
    }
  }
  if (options.stats_path) {
    if (Status st =
            formats::writeFileBytes(*options.stats_path, formats::meshingReportJson(*meshed));
        !st.ok()) {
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
  meshing::MeshingParams& p = o.params;
  CLI::App* app = root.add_subcommand(
      "mesh",
      "Mesh one scan: angular Delaunay, shadow filter, decimation that keeps every retained point "
      "within "
      "--max-error-m of the final mesh and every point of the final surface within it of the "
      "full-resolution one (proven, unless --no-prove-surface; both in the summary and --stats), "
      "statistics. Writes "
      "the final mesh as binary PLY in the "
      "sensor frame; "
      "without --sidecar the pose is a CSA .gt's beside the scan (scan.gt for scan.xyz), else "
      "a PCD's VIEWPOINT, else the identity, and the sensor defaults apply (a LAS scan, in the "
      "site frame, needs the sidecar's or the .gt's pose).");
  cmd->app = app;
  app->allow_extras();  // so that stray arguments get exit code 2 like every other usage error

  cmd->scan_arg =
      app->add_option(
             "scan", o.scan_path,
             "Point file: PLY, XYZ (.xyz, .csv, .txt), PCD or LAS, recognised by its first "
             "bytes (required)")
          ->type_name("SCAN");
  app->add_option("--sidecar", o.sidecar_path, "Sidecar JSON with the pose and sensor")
      ->type_name("S.json");
  cmd->output_flag = app->add_option("-o,--output", o.output_path,
                                     "Final mesh, binary PLY, sensor frame (required)")
                         ->type_name("MESH.ply");
  app->add_option(
         "--full-res", o.full_res_path,
         "Also write the full-resolution mesh (after the shadow filter, before decimation)")
      ->type_name("FULL.ply");
  app->add_option("--stats", o.stats_path, "Also write the statistics and stage report as JSON")
      ->type_name("STATS.json");

  cli::addMeshingOptions(*app, cmd->flags, p);
  // One scan at a time here, so the stages may use every core (the output
  // is the same for any count).
  p.threads = std::clamp(std::thread::hardware_concurrency(), 1u, 256u);
  addNumber(*app, cmd->flags, "--threads", "threads", p.threads,
            "Meshing threads, [1, 256]; the mesh is the same for any count");

  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runMesh(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
