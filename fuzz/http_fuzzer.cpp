// The HTTP request path behind the transport: Service::admit, then
// Service::handle (router, auth, every handler and the storage calls they
// make), on a throwaway in-memory atlas made afresh for each input so that a
// finding reproduces from its input alone. The atlas holds two submaps, a
// graph edge between them, a DEM and a token per role; the web root holds an
// index.html and one asset.
//
// The input is up to kMaxRequests requests separated by lines "%%". Each is
//   METHOD TARGET
//   name: value          (any number of header lines)
//                        (a blank line)
//   body                 (the rest, up to the separator)
// Header names are lower-cased as the transport does. "$ADMIN", "$OPERATOR"
// and "$ROVER" in a header value become the tokens of those roles (the
// rover's is named rover-1), so inputs reach past the token check.
//
// TA_FUZZ_VERBOSE=1 prints each request's method, target and answer (to see
// what a corpus input reaches).
//
// Checks: nothing crashes or throws; every answer is a status in 100..599 and
// never 500 (a client's input is never an internal error); admit's refusal
// is the answer handle gives; a deferred answer answers when its deadline is
// over.

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "ta/api/service.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/tokens.hpp"

namespace {

using namespace ta;

constexpr std::size_t kMaxRequests = 4;

// Fixed tokens (shaped as storage::generateToken makes them: "ta_" and 43
// base64url characters) rather than random ones, so that every run of an
// input is the same run.
struct Tokens {
  std::string admin = "ta_fuzzAdmin_0123456789abcdefghijklmnopqrstuvA";
  std::string operator_ = "ta_fuzzOperator_0123456789abcdefghijklmnopqrsA";
  std::string rover = "ta_fuzzRover_0123456789abcdefghijklmnopqrstuvA";
};

const Tokens& tokens() {
  static const Tokens t;
  TA_FUZZ_CHECK(storage::looksLikeToken(t.admin) && storage::looksLikeToken(t.operator_) &&
                storage::looksLikeToken(t.rover));
  return t;
}

// A folder with index.html and assets/viewer.js, removed at exit. Held by a
// pointer that is never freed, so the exit handler outlives no string.
const std::string& webRoot() {
  static const std::string* root = [] {
    char pattern[] = "/tmp/ta-fuzz-web-XXXXXX";
    TA_FUZZ_CHECK(mkdtemp(pattern) != nullptr);
    const std::filesystem::path dir(pattern);
    std::filesystem::create_directory(dir / "assets");
    std::ofstream(dir / "index.html") << "<!doctype html><title>atlas</title>\n";
    std::ofstream(dir / "assets" / "viewer.js") << "export const x = 1;\n";
    return new std::string(dir.string());
  }();
  static const int removed_at_exit = std::atexit([] { std::filesystem::remove_all(*root); });
  (void)removed_at_exit;
  return *root;
}

ScanId scanIdOf(std::uint8_t n) {
  std::array<std::uint8_t, 16> b{};
  b[0] = 0xa7;
  b[6] = 0x40;  // version 4
  b[8] = 0x80;  // RFC 4122 variant
  b[15] = n;
  return ScanId(b);
}

// A queued three-point scan stored as a 1 m square submap (two triangles) 2 m
// ahead of the sensor, without meshing: what storage needs, and fast.
void addSquare(storage::Atlas& atlas, std::uint8_t n, double x_m) {
  Scan scan;
  scan.meta.scan_id = scanIdOf(n);
  scan.meta.rover_id = "rover-1";
  scan.meta.captured_at_ms = 1'800'000'000'000 + n * 1000;
  scan.meta.T_WS.translation_m = {x_m, 0, 0.5};
  scan.cloud.points_s = {{2, 0, -0.5f}, {2, 1, -0.5f}, {3, 0, -0.5f}};
  TA_FUZZ_CHECK(atlas.enqueueScan(scan, 1).ok());

  meshing::MeshedScan m;
  m.mesh.vertices_s = {{2, -0.5f, -0.5f}, {3, -0.5f, -0.5f}, {3, 0.5f, -0.5f}, {2, 0.5f, -0.5f}};
  m.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.full_resolution = m.mesh;
  m.report.decimation.vertices_before = 4;
  m.report.decimation.triangles_before = 2;
  m.statistics.total_area_m2 = 1;
  m.statistics.projected_area_m2 = 1;
  m.statistics.slope_histogram.counts.assign(18, 0);
  m.statistics.slope_histogram.counts[0] = 2;
  m.statistics.slope_histogram.area_fraction.assign(18, 0.0);
  m.statistics.slope_histogram.area_fraction[0] = 1.0;
  m.statistics.slope_histogram_full = m.statistics.slope_histogram;

  storage::SubmapSource source;
  source.meta = scan.meta;
  source.input_points = scan.cloud.size();
  source.decimation.reserved_error_m = 0.0015;
  source.software = "fuzz";
  TA_FUZZ_CHECK(atlas.storeSubmap(source, m).ok());
}

std::unique_ptr<storage::Atlas> throwawayAtlas() {
  auto opened = storage::Atlas::open(":memory:");
  TA_FUZZ_CHECK(opened.ok());
  auto atlas = std::move(opened).value();
  const Tokens& t = tokens();
  TA_FUZZ_CHECK(
      atlas->addToken("fuzz-admin", storage::Role::kAdmin, storage::tokenDigest(t.admin)).ok());
  TA_FUZZ_CHECK(
      atlas->addToken("fuzz-operator", storage::Role::kOperator, storage::tokenDigest(t.operator_))
          .ok());
  TA_FUZZ_CHECK(
      atlas->addToken("rover-1", storage::Role::kRover, storage::tokenDigest(t.rover)).ok());
  addSquare(*atlas, 1, 0);
  addSquare(*atlas, 2, 1);
  storage::GraphEdge edge;
  edge.from = SubmapId{1};
  edge.to = SubmapId{2};
  edge.T_from_to.translation_m = {1, 0, 0};
  edge.source = "fuzz";
  TA_FUZZ_CHECK(atlas->addGraphEdge(edge).ok());
  DemGrid dem;
  dem.ncols = 4;
  dem.nrows = 3;
  dem.x0_m = -2;
  dem.y0_m = -2;
  dem.cell_m = 1;
  dem.heights_m = {0, 0.1f, 0.2f, 0.3f, 0, 0.1f, 0.2f, 0.3f, 0, 0.1f, 0.2f, 0.3f};
  TA_FUZZ_CHECK(atlas->importDem(dem, "fuzz").ok());
  return atlas;
}

void replaceAll(std::string& text, std::string_view from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
}

std::string lowerCase(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

// Pops the next line of `rest` (without its "\n" and a trailing "\r").
std::string_view popLine(std::string_view& rest) {
  const std::size_t nl = rest.find('\n');
  std::string_view line = rest.substr(0, nl);
  rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

api::Request requestOf(std::string_view text) {
  api::Request req;
  std::string_view line = popLine(text);
  const std::size_t sp = line.find(' ');
  req.method = std::string(line.substr(0, sp));
  if (sp != std::string_view::npos) {
    std::string_view target = line.substr(sp + 1);
    target = target.substr(0, target.find(' '));  // drop an "HTTP/1.1"
    req.target = std::string(target);
  }
  while (!text.empty()) {
    line = popLine(text);
    if (line.empty()) break;
    const std::size_t colon = line.find(':');
    std::string_view value = colon == std::string_view::npos ? "" : line.substr(colon + 1);
    while (!value.empty() && (value.front() == ' ' || value.front() == '\t'))
      value.remove_prefix(1);
    std::string v(value);
    replaceAll(v, "$ADMIN", tokens().admin);
    replaceAll(v, "$OPERATOR", tokens().operator_);
    replaceAll(v, "$ROVER", tokens().rover);
    req.headers.emplace_back(lowerCase(line.substr(0, colon)), std::move(v));
  }
  req.body = std::string(text);
  return req;
}

bool verbose() {
  static const bool on = std::getenv("TA_FUZZ_VERBOSE") != nullptr;
  return on;
}

void checkAnswer(const api::Response& r) {
  TA_FUZZ_CHECK(r.status >= 100 && r.status <= 599);
  if (r.status == 500) {
    std::fprintf(stderr, "500: %.*s\n",
                 static_cast<int>(std::min<std::size_t>(r.body.size(), 2000)), r.body.data());
  }
  TA_FUZZ_CHECK(r.status != 500);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view input = fuzz::bytesOf(data, size);
  auto atlas = throwawayAtlas();
  api::ServiceOptions options;
  options.web_root = webRoot();
  const api::Service service({"fuzz", ":memory:"}, *atlas, options);

  for (std::size_t n = 0; n < kMaxRequests && !input.empty(); ++n) {
    const std::size_t sep = input.find("\n%%\n");
    const api::Request request = requestOf(input.substr(0, sep));
    input.remove_prefix(sep == std::string_view::npos ? input.size() : sep + 4);

    const api::Admission admission = service.admit(request);
    api::Response response = service.handle(request);
    if (verbose()) {
      std::fprintf(stderr, "%s %s -> %d%s %.200s\n", request.method.c_str(), request.target.c_str(),
                   response.status, response.deferred ? " (deferred)" : "",
                   response.status >= 400 ? response.body.c_str() : "");
    }
    if (admission.refusal) {
      checkAnswer(*admission.refusal);
      TA_FUZZ_CHECK(response.status == admission.refusal->status);
    }
    if (response.deferred) {
      // Polled once early and once past the deadline, without sleeping.
      auto early = response.deferred->poll(false);
      if (early) checkAnswer(*early);
      auto last = response.deferred->poll(true);
      TA_FUZZ_CHECK(last.has_value());
      checkAnswer(*last);
    } else {
      checkAnswer(response);
    }
  }
  return 0;
}
