// `triangulate_bench`: triangulateScan alone on one simulated scan, its time
// per run at a thread count and a fingerprint of its result (equal for every
// thread count). --parts P forces P elevation parts (1: the one-part code).
// --stock times, instead, CGAL's Delaunay triangulation as it comes on the
// same sites (stock_delaunay.hpp). --pan scans 360 deg instead of the 40 deg
// raster, so the seam's code runs.
//
//   build/bench/triangulate_bench --one N [--threads T] [--repeat R] [--parts P] [--stock] [--pan]
//   [--x X --y Y --yaw DEG]
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "stock_delaunay.hpp"
#include "ta/meshing/triangulate.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "triangulate_detail.hpp"

namespace {

std::uint64_t fingerprint(const ta::meshing::Triangulation& t) {
  std::uint64_t h = 1469598103934665603ULL;
  const auto mix = [&h](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ULL;
  };
  mix(t.mesh.vertices_s.data(), t.mesh.vertices_s.size() * sizeof(t.mesh.vertices_s[0]));
  mix(t.mesh.triangles.data(), t.mesh.triangles.size() * sizeof(t.mesh.triangles[0]));
  mix(t.source_index.data(), t.source_index.size() * sizeof(t.source_index[0]));
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t points = 31000, repeat = 5;
  unsigned threads = 1;
  std::size_t parts = 0;  // 0: as triangulateScan chooses
  bool stock = false;
  bool pan = false;
  double x = 30.0, y = 6.0, yaw = 60.0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--one") && i + 1 < argc)
      points = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = static_cast<unsigned>(std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
      repeat = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--parts") && i + 1 < argc)
      parts = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--stock"))
      stock = true;
    else if (!std::strcmp(argv[i], "--pan"))
      pan = true;
    else if (!std::strcmp(argv[i], "--x") && i + 1 < argc)
      x = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--y") && i + 1 < argc)
      y = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--yaw") && i + 1 < argc)
      yaw = std::atof(argv[++i]);
    else {
      std::fprintf(stderr,
                   "usage: triangulate_bench --one N [--threads T] [--repeat R] [--parts P] "
                   "[--stock] [--pan] "
                   "[--x X --y Y --yaw DEG]\n");
      return 2;
    }
  }
  auto site = ta::sim::Site::build({});
  if (!site.ok()) return 1;
  ta::sim::LidarParams lidar;
  lidar.target_points = points;
  lidar.threads = 0;
  lidar.pan = pan;
  ta::sim::ScanRequest request;
  request.rover = {x, y, yaw};
  auto sim = ta::sim::simulateScan(*site, request, lidar);
  if (!sim.ok()) return 1;
  std::vector<double> ms;
  if (stock) {
    const ta::bench::StockDelaunay dt(sim->scan.cloud);
    for (std::size_t r = 0; r <= repeat; ++r) {
      const auto run = dt.time();
      ms.push_back(run.ms);
      std::printf("stock run %zu: %.1f ms, %zu sites, %zu vertices, %zu faces\n", r, run.ms,
                  run.sites, run.vertices, run.faces);
    }
    std::sort(ms.begin(), ms.end());
    std::printf("stock median %.1f ms\n", ms[ms.size() / 2]);
    return 0;
  }
  for (std::size_t r = 0; r <= repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t parts_used = 0;
    auto t = ta::meshing::detail::triangulateScanInParts(sim->scan.cloud, ta::meshing::CropParams{},
                                                         threads, parts, &parts_used);
    const auto t1 = std::chrono::steady_clock::now();
    if (!t.ok()) {
      std::fprintf(stderr, "triangulate_bench: %s\n", t.error().message().c_str());
      return 1;
    }
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    std::printf("run %zu: %.1f ms, %zu points, %zu triangles, parts %zu, fingerprint %016llx\n", r,
                ms.back(), t->report.input_points, t->report.triangles, parts_used,
                static_cast<unsigned long long>(fingerprint(*t)));
  }
  std::sort(ms.begin(), ms.end());
  std::printf("median %.1f ms (threads %u)\n", ms[ms.size() / 2], threads);
  return 0;
}
