// `draco_bench`: the submap codec (storage/src/draco_codec) on simulator
// scans of ~31k and ~500k points meshed at the defaults (target 0.9, 1.5 cm):
// bytes per triangle and encode / decode time of Draco, side by side with
// binary PLY (ta::writeMeshPly) and gzip'd binary PLY (zlib level 6) of the
// same mesh; then Draco's speed settings and quantization budgets, and what
// a scan's intensity and colour cost when they ride along.
//
//   build/bench/draco_bench [--quick]     (--quick: the 31k scan only)
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "draco_codec.hpp"
#include "ta/formats/ply.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace {

constexpr double kBudgetM = 0.001;  // the quantization budget of the main table

[[noreturn]] void die(const std::string& message) {
  std::fprintf(stderr, "draco_bench: %s\n", message.c_str());
  std::exit(1);
}

const ta::sim::Site& site() {
  static const ta::sim::Site s = [] {
    auto built = ta::sim::Site::build({});
    if (!built.ok()) die(built.error().message());
    return std::move(built).value();
  }();
  return s;
}

// The same look as mesh_bench's stage rows.
ta::meshing::MeshedScan meshedScan(std::size_t points) {
  ta::sim::LidarParams lidar;
  lidar.target_points = points;
  lidar.threads = 0;
  ta::sim::ScanRequest request;
  request.rover = {30.0, 6.0, 60.0};
  auto sim = ta::sim::simulateScan(site(), request, lidar);
  if (!sim.ok()) die(sim.error().message());
  auto meshed = ta::meshing::meshScan(sim->scan, {});
  if (!meshed.ok()) die(meshed.error().message());
  return std::move(meshed).value();
}

double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

// Median CPU time of this thread over `runs` calls, in ms: the codec is
// single-threaded, and CPU time keeps other load on the machine out of the
// figures better than wall time does.
double medianMs(int runs, const std::function<void()>& f) {
  std::vector<double> ms;
  f();  // warm-up: page faults of the first allocation, cold caches
  for (int i = 0; i < runs; ++i) {
    const double t0 = threadCpuMs();
    f();
    ms.push_back(threadCpuMs() - t0);
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

std::string gzip(const std::string& in, int level) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header and trailer, as `gzip -6` writes.
  if (deflateInit2(&z, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    die("deflateInit2 failed");
  std::string out(deflateBound(&z, static_cast<uLong>(in.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  if (deflate(&z, Z_FINISH) != Z_STREAM_END) die("deflate did not finish");
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

std::string gunzip(const std::string& in, std::size_t size) {
  z_stream z{};
  if (inflateInit2(&z, 15 + 16) != Z_OK) die("inflateInit2 failed");
  std::string out(size, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  if (inflate(&z, Z_FINISH) != Z_STREAM_END) die("inflate did not finish");
  out.resize(z.total_out);
  inflateEnd(&z);
  return out;
}

struct Scan {
  const char* label;
  ta::meshing::MeshedScan meshed;
  int runs;
};

double perTriangle(std::size_t bytes, const ta::Mesh& mesh) {
  return static_cast<double>(bytes) / static_cast<double>(mesh.triangleCount());
}

ta::storage::DracoEncoding encodeOrDie(const ta::Mesh& mesh, double budget_m,
                                       const ta::storage::DracoSpeed& speed) {
  auto enc = ta::storage::encodeDraco(mesh, budget_m, speed);
  if (!enc.ok()) die(enc.error().message());
  return std::move(enc).value();
}

ta::Mesh decodeOrDie(const std::string& bytes) {
  auto dec = ta::storage::decodeDraco(bytes, "bench");
  if (!dec.ok()) die(dec.error().message());
  return std::move(dec).value();
}

void formatTable(const std::vector<Scan>& scans) {
  std::printf(
      "Formats, quantization budget %.1f mm, Draco at encodeDraco's speed (%d/%d); times are this "
      "thread's "
      "CPU ms, median of",
      1e3 * kBudgetM, ta::storage::DracoSpeed{}.encoding, ta::storage::DracoSpeed{}.decoding);
  for (const auto& s : scans) std::printf(" %d runs (%s)", s.runs, s.label);
  std::printf("\n\n");
  std::printf(
      "| scan | triangles | format | bytes/triangle | encode ms | decode ms | max error after "
      "decode mm |\n"
      "|---|---|---|---|---|---|---|\n");
  for (const auto& s : scans) {
    const ta::Mesh& mesh = s.meshed.mesh;
    ta::storage::DracoEncoding enc;
    const double enc_ms = medianMs(s.runs, [&] { enc = encodeOrDie(mesh, kBudgetM, {}); });
    ta::Mesh decoded;
    const double dec_ms = medianMs(s.runs, [&] { decoded = decodeOrDie(enc.bytes); });
    // Against the full-resolution mesh: the decimation bound plus quantization.
    const double err = ta::meshing::measureMaxError(s.meshed.full_resolution.vertices_s, decoded);
    std::printf("| %s | %zu | Draco %d bits (bound %.3f mm) | %.2f | %.2f | %.2f | %.2f |\n",
                s.label, mesh.triangleCount(), enc.position_bits, 1e3 * enc.quantization_error_m,
                perTriangle(enc.bytes.size(), mesh), enc_ms, dec_ms, 1e3 * err);

    std::string ply;
    const double ply_ms = medianMs(s.runs, [&] { ply = ta::formats::writeMeshPly(mesh); });
    const double ply_err = ta::meshing::measureMaxError(s.meshed.full_resolution.vertices_s, mesh);
    std::printf("| %s | %zu | binary PLY | %.2f | %.2f | - | %.2f |\n", s.label,
                mesh.triangleCount(), perTriangle(ply.size(), mesh), ply_ms, 1e3 * ply_err);

    std::string gz;
    const double gz_ms = medianMs(s.runs, [&] { gz = gzip(ta::formats::writeMeshPly(mesh), 6); });
    std::string back;
    const double gunzip_ms = medianMs(s.runs, [&] { back = gunzip(gz, ply.size()); });
    if (back != ply) die("gzip round trip changed the PLY");
    std::printf("| %s | %zu | binary PLY + gzip -6 | %.2f | %.2f | %.2f | %.2f |\n", s.label,
                mesh.triangleCount(), perTriangle(gz.size(), mesh), gz_ms, gunzip_ms,
                1e3 * ply_err);
  }
  std::printf(
      "\nencode: bytes from the mesh (PLY + gzip: writing the PLY and deflating it); decode: the "
      "mesh back "
      "from Draco, the PLY bytes back from gzip (no PLY parse: terrain-atlas has no mesh PLY "
      "reader); "
      "max error: every point the full-resolution mesh kept, to the mesh as decoded\n");
  std::fflush(stdout);
}

void speedTable(const std::vector<Scan>& scans) {
  std::printf("\nDraco speed settings (encoding = decoding speed), budget %.1f mm\n\n",
              1e3 * kBudgetM);
  std::printf("| speed | coder |");
  for (const auto& s : scans) std::printf(" %s bytes/tri | enc ms | dec ms |", s.label);
  std::printf("\n|---|---|");
  for (std::size_t i = 0; i < scans.size(); ++i) std::printf("---|---|---|");
  std::printf("\n");
  for (int speed = 0; speed <= 10; ++speed) {
    const char* coder = speed < 2   ? "valence, multi-parallelogram"
                        : speed < 5 ? "valence, parallelogram"
                        : speed < 8 ? "standard, parallelogram"
                                    : "standard, difference";
    std::printf("| %d | %s |", speed, coder);
    for (const auto& s : scans) {
      const ta::storage::DracoSpeed ds{speed, speed};
      ta::storage::DracoEncoding enc;
      const double enc_ms =
          medianMs(s.runs, [&] { enc = encodeOrDie(s.meshed.mesh, kBudgetM, ds); });
      const double dec_ms = medianMs(s.runs, [&] { decodeOrDie(enc.bytes); });
      std::printf(" %.3f | %.2f | %.2f |", perTriangle(enc.bytes.size(), s.meshed.mesh), enc_ms,
                  dec_ms);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
}

void budgetTable(const std::vector<Scan>& scans) {
  std::printf("\nQuantization budgets, encodeDraco's speed\n\n");
  std::printf("| budget mm |");
  for (const auto& s : scans) std::printf(" %s bits | bound mm | bytes/tri |", s.label);
  std::printf("\n|---|");
  for (std::size_t i = 0; i < scans.size(); ++i) std::printf("---|---|---|");
  std::printf("\n");
  for (const double budget_m : {0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.004}) {
    std::printf("| %.2f |", 1e3 * budget_m);
    for (const auto& s : scans) {
      const auto enc = encodeOrDie(s.meshed.mesh, budget_m, {});
      std::printf(" %d | %.3f | %.2f |", enc.position_bits, 1e3 * enc.quantization_error_m,
                  perTriangle(enc.bytes.size(), s.meshed.mesh));
    }
    std::printf("\n");
  }
  std::fflush(stdout);
}

// An intensity as a 16-bit LIDAR reports it: whole numbers falling with
// range, times a reflectance that varies over the ground, plus noise
// (deterministic in the vertex).
std::vector<float> lidarIntensity(const ta::Mesh& mesh) {
  std::vector<float> out;
  out.reserve(mesh.vertices_s.size());
  std::uint64_t h = 0x9E3779B97F4A7C15ull;
  for (const auto& p : mesh.vertices_s) {
    h = h * 6364136223846793005ull + 1442695040888963407ull;
    const double noise = static_cast<double>(h >> 40) / static_cast<double>(1ull << 24);
    const double reflectance = 0.6 + 0.3 * std::sin(3.0 * p.x()) * std::cos(2.0 * p.y());
    const double r2 = p.cast<double>().squaredNorm();
    out.push_back(static_cast<float>(std::round(std::clamp(
        40000.0 * reflectance / (1.0 + r2 / 25.0) * (0.9 + 0.2 * noise), 0.0, 65535.0))));
  }
  return out;
}

// A colour as a camera paints a scan: a reddish ground, shaded by a slowly
// varying albedo, plus per-vertex noise (deterministic in the vertex); at
// 16 bits the same colour with noise in its low byte too.
std::vector<ta::Rgb> cameraColour(const ta::Mesh& mesh, int bits) {
  std::vector<ta::Rgb> out;
  out.reserve(mesh.vertices_s.size());
  std::uint64_t h = 0xC2B2AE3D27D4EB4Full;
  const double base[3] = {182, 112, 74};
  const double top = bits == 16 ? 65535 : 255;
  for (const auto& p : mesh.vertices_s) {
    const double albedo = 0.8 + 0.2 * std::sin(1.7 * p.x()) * std::cos(1.3 * p.y());
    ta::Rgb c;
    for (int k = 0; k < 3; ++k) {
      h = h * 6364136223846793005ull + 1442695040888963407ull;
      const double noise = static_cast<double>(h >> 40) / static_cast<double>(1ull << 24) - 0.5;
      const double v = (base[k] * albedo + 12.0 * noise) * (top / 255.0);
      c[k] = static_cast<std::uint16_t>(std::lround(std::clamp(v, 0.0, top)));
    }
    out.push_back(c);
  }
  return out;
}

void attributeTable(const std::vector<Scan>& scans) {
  std::printf("\nPer-vertex attributes, budget %.1f mm, encodeDraco's speed\n\n", 1e3 * kBudgetM);
  std::printf(
      "| scan | triangles | attributes | bytes | bytes/triangle |\n|---|---|---|---|---|\n");
  for (const auto& s : scans) {
    ta::Mesh mesh = s.meshed.mesh;
    const auto bare = encodeOrDie(mesh, kBudgetM, {});
    mesh.intensity = lidarIntensity(mesh);
    const auto with = encodeOrDie(mesh, kBudgetM, {});
    const ta::Mesh back = decodeOrDie(with.bytes);
    if (back.intensity.size() != back.vertexCount()) die("the intensity did not come back");
    std::printf("| %s | %zu | none | %zu | %.2f |\n", s.label, mesh.triangleCount(),
                bare.bytes.size(), perTriangle(bare.bytes.size(), mesh));
    std::printf("| %s | %zu | intensity (16-bit) | %zu | %.2f |\n", s.label, mesh.triangleCount(),
                with.bytes.size(), perTriangle(with.bytes.size(), mesh));
    for (const int bits : {8, 16}) {
      ta::Mesh coloured = s.meshed.mesh;
      coloured.colour = cameraColour(coloured, bits);
      coloured.colour_bits = bits;
      const auto colour = encodeOrDie(coloured, kBudgetM, {});
      const ta::Mesh colour_back = decodeOrDie(colour.bytes);
      if (colour_back.colour.size() != colour_back.vertexCount() || colour_back.colour_bits != bits)
        die("the colour did not come back");
      std::printf("| %s | %zu | colour (%d-bit) | %zu | %.2f |\n", s.label,
                  coloured.triangleCount(), bits, colour.bytes.size(),
                  perTriangle(colour.bytes.size(), coloured));
      coloured.intensity = mesh.intensity;
      const auto both = encodeOrDie(coloured, kBudgetM, {});
      std::printf("| %s | %zu | intensity (16-bit) + colour (%d-bit) | %zu | %.2f |\n", s.label,
                  coloured.triangleCount(), bits, both.bytes.size(),
                  perTriangle(both.bytes.size(), coloured));
    }
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else {
      std::fprintf(stderr, "usage: draco_bench [--quick]\n");
      return 2;
    }
  }
  std::printf(
      "draco_bench on %u hardware threads; codec single-threaded; meshes at target 0.9, 1.5 cm\n\n",
      std::thread::hardware_concurrency());
  std::vector<Scan> scans;
  scans.push_back({"31k", meshedScan(31'000), 15});
  if (!quick) scans.push_back({"500k", meshedScan(500'000), 9});
  formatTable(scans);
  speedTable(scans);
  budgetTable(scans);
  attributeTable(scans);
  return 0;
}
