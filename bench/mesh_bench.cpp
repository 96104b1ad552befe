// `mesh_bench`: the meshing pipeline's speed, memory and decimation quality
// on simulator scans, and the source work's Table 1 on a simulated campaign,
// side by side with the source work's own pipeline as VTK does it
// (bench/vtk_pipeline.py) on the same scans, both measured the same way.
//
//   build/bench/mesh_bench [--quick] [--no-vtk] [--scans N]
//   build/bench/mesh_bench --one N [--threads T] [--repeat R] [--dump FILE] [--vtk] [--yardstick]
//                          [--prove [--refine R]]
//
// --one N simulates one scan of about N points, meshes it once in this
// process and prints its stage row, the peak resident growth and its mesh's
// fingerprint: the run to put under valgrind (massif, callgrind), heaptrack
// or /usr/bin/time -v. --repeat R meshes it R times more and prints a row
// each, so a profiler (perf record) sees the pipeline rather than the
// simulator, and one slow run on a busy machine shows as what it is. --dump writes the final mesh
// (raw, see writeRawMesh) so two builds' outputs can be compared byte for byte. --vtk runs the VTK
// pipeline on the same scan at target 90 % and prints the side-by-side (the
// full run does this for a 500k-point scan after the campaign's).
// --prove also proves direction (b) of the bound (surface_proof.hpp) and
// prints its attained and proven values; it costs seconds, so it is off for
// the timed runs; --refine R refines the proven value toward the attained
// one for R rounds (MeshingParams::surface_refine_rounds). --yardstick times CGAL's stock Delaunay
// triangulation of the same sites right after each run (stock_delaunay.hpp) and prints each run's
// total as a multiple of it: a pair run seconds apart sees the same host, so the median multiple
// holds still where the times do not, and scaled by the issue's 0.37 s at 500k points it says what
// the run would take there.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "stock_delaunay.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/terrain/decimation_table.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  bool quick = false;
  bool vtk = true;
  std::size_t scans = 91;
  std::size_t one = 0;     // --one N: a single scan of about N points
  std::string dump;        // --dump FILE: its final mesh
  unsigned threads = 1;    // --threads T: MeshingParams::threads for --one
  bool one_vtk = false;    // --vtk with --one: the VTK side-by-side on that scan
  std::size_t repeat = 0;  // --repeat R with --one: R more runs
  bool yardstick = false;  // --yardstick with --one: the stock Delaunay after each run
  bool prove = false;      // --prove with --one: prove direction (b) of the bound too
  int refine = 0;          // --refine R with --prove: MeshingParams::surface_refine_rounds
};

// CGAL's stock Delaunay of 500k points on the issue's machine, seconds.
constexpr double kIssueStock500kSeconds = 0.37;

const ta::sim::Site& site() {
  static const ta::sim::Site s = [] {
    auto built = ta::sim::Site::build({});
    if (!built.ok()) {
      std::fprintf(stderr, "mesh_bench: %s\n", built.error().message().c_str());
      std::exit(1);
    }
    return std::move(built).value();
  }();
  return s;
}

ta::Scan simulate(double x, double y, double yaw, std::size_t points, double max_range_m = 50.0) {
  ta::sim::LidarParams lidar;
  lidar.target_points = points;
  lidar.threads = 0;
  lidar.max_range_m = max_range_m;
  ta::sim::ScanRequest request;
  request.rover = {x, y, yaw};
  auto sim = ta::sim::simulateScan(site(), request, lidar);
  if (!sim.ok()) {
    std::fprintf(stderr, "mesh_bench: %s\n", sim.error().message().c_str());
    std::exit(1);
  }
  return std::move(sim->scan);
}

long maxRssKb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

// Peak resident memory growth of one meshScan of a scan of about `points`
// points, per input point: measured by `mesh_bench --one` in a fresh process
// (the same simulated scan), so no earlier run's freed memory, which a forked
// child could reuse without growing, hides any of it.
double peakBytesPerPoint(std::size_t points, unsigned threads) {
  // popen runs a shell, so /proc/self/exe is resolved here, not there.
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec) return -1;
  const std::string command =
      "'" + self + "' --one " + std::to_string(points) + " --threads " + std::to_string(threads);
  FILE* child = popen(command.c_str(), "r");
  if (child == nullptr) return -1;
  double per_point = -1;
  char line[512];
  while (std::fgets(line, sizeof line, child) != nullptr) {
    std::sscanf(line, "peak_bytes_per_point %lf", &per_point);
  }
  return pclose(child) == 0 ? per_point : -1;
}

double stageSeconds(const ta::meshing::MeshingReport& r, const std::string& name) {
  for (const auto& s : r.stages) {
    if (s.stage == name) return s.seconds;
  }
  return 0;
}

// Median of `runs` pipeline runs; returns the report of the median run.
ta::meshing::MeshedScan timedMesh(const ta::Scan& scan, const ta::meshing::MeshingParams& params,
                                  int runs) {
  std::vector<ta::meshing::MeshedScan> results;
  for (int i = 0; i < runs; ++i) {
    auto meshed = ta::meshing::meshScan(scan, params);
    if (!meshed.ok()) {
      std::fprintf(stderr, "mesh_bench: %s\n", meshed.error().message().c_str());
      std::exit(1);
    }
    results.push_back(std::move(meshed).value());
  }
  std::sort(results.begin(), results.end(), [](const auto& a, const auto& b) {
    return a.report.total_seconds < b.report.total_seconds;
  });
  return std::move(results[results.size() / 2]);
}

void printStageRow(const char* label, const ta::Scan& scan, const ta::meshing::MeshedScan& m,
                   double bytes_per_point) {
  const auto& r = m.report;
  std::printf(
      "| %s | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.2f %% | %.2f | %.0f |\n", label,
      scan.cloud.size(), 1e3 * stageSeconds(r, "triangulate"), 1e3 * stageSeconds(r, "shadow"),
      1e3 * stageSeconds(r, "decimate"), 1e3 * stageSeconds(r, "statistics"), 1e3 * r.total_seconds,
      100 * r.decimation.achieved_ratio, 1e3 * r.decimation.measured_max_error_m, bytes_per_point);
}

struct Aggregate {
  std::vector<double> points_before, points_after, tris_before, tris_after, ratio, err, seconds;
  void add(const ta::meshing::MeshedScan& m) {
    const auto& d = m.report.decimation;
    points_before.push_back(static_cast<double>(d.vertices_before));
    points_after.push_back(static_cast<double>(d.vertices_after));
    tris_before.push_back(static_cast<double>(d.triangles_before));
    tris_after.push_back(static_cast<double>(d.triangles_after));
    ratio.push_back(d.achieved_ratio);
    err.push_back(d.measured_max_error_m);
    seconds.push_back(m.report.total_seconds);
  }
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (const double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}
double maxOf(const std::vector<double>& v) {
  return v.empty() ? 0 : *std::max_element(v.begin(), v.end());
}
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Raw little-endian mesh files shared with bench/vtk_pipeline.py:
// uint32 vertex count, uint32 triangle count, float32 xyz..., uint32 abc...
bool writeRawPoints(const std::filesystem::path& path, const std::vector<Eigen::Vector3f>& points) {
  std::ofstream out(path, std::ios::binary);
  const std::uint32_t n = static_cast<std::uint32_t>(points.size()), t = 0;
  out.write(reinterpret_cast<const char*>(&n), 4);
  out.write(reinterpret_cast<const char*>(&t), 4);
  for (const auto& p : points) out.write(reinterpret_cast<const char*>(p.data()), 12);
  return static_cast<bool>(out);
}

bool readRawMesh(const std::filesystem::path& path, ta::Mesh& mesh) {
  std::ifstream in(path, std::ios::binary);
  std::uint32_t n = 0, t = 0;
  in.read(reinterpret_cast<char*>(&n), 4);
  in.read(reinterpret_cast<char*>(&t), 4);
  if (!in || n > (1u << 26) || t > (1u << 27)) return false;
  mesh.vertices_s.resize(n);
  mesh.triangles.resize(t);
  in.read(reinterpret_cast<char*>(mesh.vertices_s.data()), static_cast<std::streamsize>(n) * 12);
  in.read(reinterpret_cast<char*>(mesh.triangles.data()), static_cast<std::streamsize>(t) * 12);
  if (!in) return false;
  for (const auto& tri : mesh.triangles) {
    for (const auto v : tri) {
      if (v >= n) return false;
    }
  }
  return true;
}

bool writeRawMesh(const std::filesystem::path& path, const ta::Mesh& mesh) {
  std::ofstream out(path, std::ios::binary);
  const auto n = static_cast<std::uint32_t>(mesh.vertices_s.size());
  const auto t = static_cast<std::uint32_t>(mesh.triangles.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  out.write(reinterpret_cast<const char*>(&t), 4);
  out.write(reinterpret_cast<const char*>(mesh.vertices_s.data()),
            static_cast<std::streamsize>(n) * 12);
  out.write(reinterpret_cast<const char*>(mesh.triangles.data()),
            static_cast<std::streamsize>(t) * 12);
  return static_cast<bool>(out);
}

// FNV-1a over the mesh's vertex and index bytes: equal meshes, equal prints.
std::uint64_t fingerprint(const ta::Mesh& mesh) {
  std::uint64_t h = 14695981039346656037ull;
  const auto mix = [&h](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  mix(mesh.vertices_s.data(), mesh.vertices_s.size() * 12);
  mix(mesh.triangles.data(), mesh.triangles.size() * 12);
  return h;
}

std::string sourceDir() {
  return TA_BENCH_SOURCE_DIR;
}

void runVtkComparison(const std::vector<ta::Scan>& scans, const std::map<double, Aggregate>& ours,
                      const std::vector<double>& targets) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("mesh_bench_vtk_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    writeRawPoints(dir / ("scan_" + std::to_string(i) + ".points"), scans[i].cloud.points_s);
  }
  const ta::meshing::ShadowParams shadow;
  char targets_arg[128] = {0};
  std::string targets_list;
  for (const double t : targets) {
    // Piecewise: GCC 12 at -O3 misreads `"," + string` as an overlapping copy (-Wrestrict).
    if (!targets_list.empty()) targets_list += ',';
    targets_list += std::to_string(t);
  }
  std::snprintf(targets_arg, sizeof targets_arg, "%s", targets_list.c_str());
  const std::string command =
      "/usr/bin/python3 " + sourceDir() + "/vtk_pipeline.py --dir " + dir.string() + " --scans " +
      std::to_string(scans.size()) + " --targets " + targets_arg +
      " --max-error-m 0.015 --max-range-jump " + std::to_string(shadow.max_range_jump) +
      " --max-incidence-deg " + std::to_string(shadow.max_incidence_deg) + " --max-edge-factor " +
      std::to_string(shadow.max_edge_factor);
  std::printf(
      "\nVTK pipeline (vtkDelaunay2D in angle space + the same shadow filter + vtkDecimatePro,\n"
      "absolute error 1.5 cm), same scans: `%s`\n\n",
      command.c_str());
  std::fflush(stdout);
  if (std::system(command.c_str()) != 0) {
    std::printf(
        "VTK pipeline failed or python3-vtk9 is missing (make bench installs it); comparison "
        "skipped.\n");
    std::filesystem::remove_all(dir);
    return;
  }
  std::printf(
      "| target | VTK ratio | VTK max error (median / max) | VTK time/scan | ours ratio | ours max "
      "error (max) | "
      "ours time/scan | time ours/VTK |\n|---|---|---|---|---|---|---|---|\n");
  for (const double target : targets) {
    std::vector<double> ratio, err, seconds;
    for (std::size_t i = 0; i < scans.size(); ++i) {
      const std::string stem =
          "scan_" + std::to_string(i) + "_" + std::to_string(std::lround(target * 100));
      ta::Mesh full, final_mesh;
      if (!readRawMesh(dir / (stem + ".full"), full) ||
          !readRawMesh(dir / (stem + ".final"), final_mesh))
        continue;
      std::ifstream t(dir / (stem + ".seconds"));
      double s = 0;
      t >> s;
      seconds.push_back(s);
      // Every point VTK's full-resolution mesh kept, against VTK's final mesh.
      std::vector<std::uint8_t> used(full.vertices_s.size(), 0);
      for (const auto& tri : full.triangles) {
        for (const auto v : tri) used[v] = 1;
      }
      std::vector<Eigen::Vector3f> kept;
      for (std::size_t k = 0; k < used.size(); ++k) {
        if (used[k]) kept.push_back(full.vertices_s[k]);
      }
      std::vector<std::uint8_t> used_final(final_mesh.vertices_s.size(), 0);
      std::size_t final_vertices = 0;
      for (const auto& tri : final_mesh.triangles) {
        for (const auto v : tri) {
          final_vertices += !used_final[v];
          used_final[v] = 1;
        }
      }
      ratio.push_back(kept.empty() ? 0
                                   : 1.0 - static_cast<double>(final_vertices) /
                                               static_cast<double>(kept.size()));
      err.push_back(ta::meshing::measureMaxError(kept, final_mesh));
    }
    const Aggregate& o = ours.at(target);
    const double vtk_time = mean(seconds);
    std::printf(
        "| %.0f %% | %.2f %% | %.1f / %.1f mm | %.1f ms | %.2f %% | %.1f mm | %.1f ms | %.2f |\n",
        target * 100, 100 * mean(ratio), 1e3 * median(err), 1e3 * maxOf(err), 1e3 * vtk_time,
        100 * mean(o.ratio), 1e3 * maxOf(o.err), 1e3 * mean(o.seconds),
        vtk_time > 0 ? mean(o.seconds) / vtk_time : 0);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick"))
      opt.quick = true;
    else if (!std::strcmp(argv[i], "--no-vtk"))
      opt.vtk = false;
    else if (!std::strcmp(argv[i], "--scans") && i + 1 < argc)
      opt.scans = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--one") && i + 1 < argc)
      opt.one = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc)
      opt.dump = argv[++i];
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      opt.threads = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
    else if (!std::strcmp(argv[i], "--vtk"))
      opt.one_vtk = true;
    else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
      opt.repeat = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--yardstick"))
      opt.yardstick = true;
    else if (!std::strcmp(argv[i], "--prove"))
      opt.prove = true;
    else if (!std::strcmp(argv[i], "--refine") && i + 1 < argc)
      opt.refine = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr,
                   "usage: mesh_bench [--quick] [--no-vtk] [--scans N] | --one N [--threads T] "
                   "[--repeat R] [--dump FILE] "
                   "[--vtk] [--yardstick] [--prove [--refine R]]\n");
      return 2;
    }
  }
  if (opt.one > 0) {
    const ta::Scan scan = simulate(30.0, 6.0, 60.0, opt.one);
    const long before = maxRssKb();
    ta::meshing::MeshingParams params;
    params.threads = opt.threads;
    params.prove_surface = opt.prove;
    params.surface_refine_rounds = opt.refine;
    auto meshed = ta::meshing::meshScan(scan, params);
    const long after = maxRssKb();
    if (!meshed.ok()) {
      std::fprintf(stderr, "mesh_bench: %s\n", meshed.error().message().c_str());
      return 1;
    }
    std::printf(
        "| scan | points | triangulate ms | shadow ms | decimate ms | statistics ms | total ms | "
        "ratio | max err "
        "mm | peak bytes/point |\n|---|---|---|---|---|---|---|---|---|---|\n");
    const double per_point =
        static_cast<double>(after - before) * 1024.0 / static_cast<double>(scan.cloud.size());
    printStageRow("one", scan, *meshed, per_point);
    // Built after the first run, so its sites are not in that run's peak.
    std::unique_ptr<ta::bench::StockDelaunay> stock;
    std::vector<double> multiples;  // of the warm runs
    const auto yardstick = [&](const ta::meshing::MeshedScan& m, bool warm) {
      if (!opt.yardstick) return;
      if (!stock) stock = std::make_unique<ta::bench::StockDelaunay>(scan.cloud);
      const double stock_ms = stock->time().ms;
      const double multiple = 1e3 * m.report.total_seconds / stock_ms;
      if (warm) multiples.push_back(multiple);
      std::printf("stock_delaunay_ms %.1f total_over_stock %.3f\n", stock_ms, multiple);
    };
    yardstick(*meshed, false);
    for (std::size_t r = 0; r < opt.repeat; ++r) {
      auto again = ta::meshing::meshScan(scan, params);
      if (!again.ok()) {
        std::fprintf(stderr, "mesh_bench: %s\n", again.error().message().c_str());
        return 1;
      }
      printStageRow("again", scan, *again, per_point);
      yardstick(*again, true);
    }
    if (!multiples.empty()) {
      const double m = median(multiples);
      std::printf(
          "yardstick: the warm runs' total is a median %.2f x the stock Delaunay of the same sites",
          m);
      if (scan.cloud.size() >= 450'000 && scan.cloud.size() <= 550'000) {
        std::printf("; at the issue's %.2f s for it, %.2f s", kIssueStock500kSeconds,
                    m * kIssueStock500kSeconds);
      }
      std::printf("\n");
    }
    std::printf(
        "max RSS %ld KiB before meshScan, %ld KiB after; mesh %zu vertices, %zu triangles, "
        "fingerprint %016llx\n",
        before, after, meshed->mesh.vertices_s.size(), meshed->mesh.triangles.size(),
        static_cast<unsigned long long>(fingerprint(meshed->mesh)));
    const auto& d = meshed->report.decimation;
    if (opt.prove)
      std::printf(
          "surface error: attained %.2f mm, proven %.2f mm (%zu triangles not proven within %.1f "
          "mm; proof %.1f ms, %d repairs keeping %zu vertices)\n",
          1e3 * d.surface_error_attained_m, 1e3 * d.surface_error_proven_m,
          d.surface_triangles_unproven, 1e3 * d.bound_m, 1e3 * d.surface_proof_seconds,
          d.surface_repairs, d.surface_kept_vertices);
    std::printf("peak_bytes_per_point %.1f\n", per_point);
    if (!opt.dump.empty() && !writeRawMesh(opt.dump, meshed->mesh)) {
      std::fprintf(stderr, "mesh_bench: cannot write %s\n", opt.dump.c_str());
      return 1;
    }
    if (opt.one_vtk) {
      std::map<double, Aggregate> ours;
      ours[params.decimation.target_ratio].add(*meshed);
      runVtkComparison({scan}, ours, {params.decimation.target_ratio});
    }
    return 0;
  }
  if (opt.quick) opt.scans = std::min<std::size_t>(opt.scans, 12);
  // Rows "1t" run the pipeline on one thread; rows "Nt" give it N
  // (MeshingParams::threads: the triangulation, shadow filter, decimation
  // and statistics split their work).
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  std::printf(
      "mesh_bench on %u hardware threads; the %ut rows run the pipeline with "
      "MeshingParams::threads = %u; "
      "median of 3 runs per row\n\n",
      cores, cores, cores);

  std::printf(
      "| scan | points | triangulate ms | shadow ms | decimate ms | statistics ms | total ms | "
      "ratio | max err mm "
      "| peak bytes/point |\n|---|---|---|---|---|---|---|---|---|---|\n");
  // Fingerprints of the final meshes, printed after the tables: two builds
  // that print the same ones made the same meshes.
  std::vector<std::string> prints;
  const auto note = [&prints](const std::string& what, std::uint64_t print) {
    char line[160];
    std::snprintf(line, sizeof line, "%s: %016llx", what.c_str(),
                  static_cast<unsigned long long>(print));
    prints.emplace_back(line);
  };
  const auto threaded = [](unsigned threads) {
    ta::meshing::MeshingParams params;
    params.threads = threads;
    params.prove_surface = false;  // the points-only pipeline (BENCHMARKS, "Meshing")
    return params;
  };
  std::vector<unsigned> thread_counts = {1};
  if (cores > 1) thread_counts.push_back(cores);
  const ta::Scan s31 = simulate(30.0, 6.0, 60.0, 31000);
  for (const unsigned t : thread_counts) {
    const ta::meshing::MeshedScan m = timedMesh(s31, threaded(t), 3);
    const std::string label = "31k, 40x40, " + std::to_string(t) + "t";
    printStageRow(label.c_str(), s31, m, peakBytesPerPoint(31000, t));
    note("31k mesh, " + std::to_string(t) + "t", fingerprint(m.mesh));
  }
  std::vector<std::size_t> series = {125'000, 500'000};
  if (!opt.quick) {
    series.push_back(1'000'000);
    series.push_back(2'000'000);
  }
  std::vector<std::string> yardsticks;
  for (const std::size_t n : series) {
    const ta::Scan s = simulate(30.0, 6.0, 60.0, n);
    for (const unsigned t : thread_counts) {
      const std::string label = std::to_string(n / 1000) + "k, 40x40, " + std::to_string(t) + "t";
      const ta::meshing::MeshedScan m = timedMesh(s, threaded(t), n > 600'000 ? 1 : 3);
      printStageRow(label.c_str(), s, m, peakBytesPerPoint(n, t));
      note(std::to_string(n / 1000) + "k mesh, " + std::to_string(t) + "t", fingerprint(m.mesh));
      if (n == 500'000) {
        // The issue's targets are for its machine, where the stock Delaunay
        // of 500k points took 0.37 s: pairs of (ours, stock) a moment apart
        // scale this host to that one (see --yardstick).
        const ta::bench::StockDelaunay stock(s.cloud);
        std::vector<double> multiples;
        for (int r = 0; r < 5; ++r) {
          const ta::meshing::MeshedScan again = timedMesh(s, threaded(t), 1);
          multiples.push_back(1e3 * again.report.total_seconds / stock.time().ms);
        }
        char line[200];
        std::snprintf(
            line, sizeof line,
            "%s: ours = median %.2f x the stock Delaunay of the same sites (5 pairs); at the "
            "issue's %.2f s for it, %.2f s",
            label.c_str(), median(multiples), kIssueStock500kSeconds,
            median(multiples) * kIssueStock500kSeconds);
        yardsticks.emplace_back(line);
      }
    }
  }
  std::printf(
      "\nThe host against the issue's machine (CGAL's stock Delaunay triangulation, "
      "stock_delaunay.hpp):\n");
  for (const auto& line : yardsticks) std::printf("  %s\n", line.c_str());
  std::fflush(stdout);

  // Table 1 on a simulated campaign.
  ta::sim::CampaignParams campaign;
  campaign.scan_count = opt.scans;
  campaign.lidar.threads = 0;
  std::vector<ta::Scan> scans;
  for (std::size_t i = 0; i < opt.scans; ++i) {
    const auto intended = static_cast<ta::TerrainClass>(i % ta::kTerrainClassCount);
    auto pose = ta::sim::chooseCampaignPose(site(), campaign, i, intended);
    if (!pose.ok()) continue;
    ta::sim::ScanRequest request;
    request.rover = *pose;
    request.scan_index = i;
    auto sim = ta::sim::simulateScan(site(), request, campaign.lidar);
    if (sim.ok()) scans.push_back(std::move(sim->scan));
  }
  const std::vector<double> targets = {0.75, 0.80, 0.90, 0.95};
  std::map<double, Aggregate> ours;
  ta::terrain::DecimationTableBuilder table1;  // the same Table 1 code as `atlas report`
  for (const double target : targets) {
    std::uint64_t print = 0;
    for (const auto& scan : scans) {
      ta::meshing::MeshingParams params;
      params.decimation.target_ratio = target;
      params.prove_surface = false;  // Table 1 of the points-only pipeline, as the source work's
      auto meshed = ta::meshing::meshScan(scan, params);
      if (meshed.ok()) {
        ours[target].add(*meshed);
        table1.add(target, *meshed);
      }
      print = print * 31 + (meshed.ok() ? fingerprint(meshed->mesh) : 0);
    }
    note("campaign meshes at target " + std::to_string(target), print);
  }
  std::printf(
      "\nTable 1 (source work: 91 scans, 1.5 cm): %zu simulated scans (seed 1, ~31k points, 5 mm "
      "noise), "
      "max error 1.5 cm\n\n",
      scans.size());
  std::printf("| | original | target 75 %% | 80 %% | 90 %% | 95 %% |\n|---|---|---|---|---|---|\n");
  const ta::terrain::DecimationTable t = table1.table();
  std::printf("| avg points | %.1f |", t.avg_points_full);
  for (const auto& c : t.columns) std::printf(" %.1f |", c.avg_points);
  std::printf("\n| avg triangles | %.1f |", t.avg_triangles_full);
  for (const auto& c : t.columns) std::printf(" %.1f |", c.avg_triangles);
  std::printf("\n| avg effective ratio | - |");
  for (const auto& c : t.columns) std::printf(" %.2f %% |", 100 * c.avg_ratio);
  std::printf("\n| std of effective ratio | - |");
  for (const auto& c : t.columns) std::printf(" %.2f %% |", 100 * c.std_ratio);
  std::printf("\n| max measured error | - |");
  for (const auto& c : t.columns) std::printf(" %.2f mm |", 1e3 * c.max_error_m);
  std::printf("\n| paper: avg effective ratio | - | 74.06 %% | 79.00 %% | 88.86 %% | 93.01 %% |\n");
  std::printf("\nFingerprints of the final meshes (equal prints, equal meshes):\n");
  for (const auto& line : prints) std::printf("  %s\n", line.c_str());
  std::fflush(stdout);

  if (opt.vtk) runVtkComparison(scans, ours, targets);
  if (opt.vtk && !opt.quick) {
    // The issue's speed comparison is on a full-range scan: 500k points,
    // ours on one thread and on every core.
    const ta::Scan s500 = simulate(30.0, 6.0, 60.0, 500'000);
    for (const unsigned threads : thread_counts) {
      std::map<double, Aggregate> one;
      one[0.90].add(timedMesh(s500, threaded(threads), 1));
      std::printf("\n500k-point scan, ours on %u thread%s:\n", threads, threads == 1 ? "" : "s");
      runVtkComparison({s500}, one, {0.90});
    }
  }
  return 0;
}
