#include "scan_files.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <system_error>

#include "ta/formats/files.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/formats/xyz.hpp"

namespace ta::tools {
namespace {

// A sidecar is a few hundred bytes; anything near this is not one.
constexpr std::uintmax_t kMaxSidecarBytes = std::uintmax_t{1} << 20;

bool fileExists(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

Result<Pose> loadCsaPose(const std::filesystem::path& gt) {
  TA_ASSIGN_OR_RETURN(const std::string text, formats::readFileBytes(gt, kMaxSidecarBytes));
  Result<Pose> pose = formats::readCsaPose(text);
  if (!pose.ok()) {
    Error error = std::move(pose).takeError();
    error.where = gt.string() + ": " + error.where;
    return error;
  }
  return pose;
}

// FNV-1a, 64 bits, over the bytes of the values given.
class Fnv64 {
 public:
  explicit Fnv64(std::uint64_t basis) : h_(basis) {}
  template <typename T>
  void add(const T& value) {
    unsigned char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    for (const unsigned char b : bytes) h_ = (h_ ^ b) * 0x100000001b3ull;
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_;
};

// A scan id from the scan's content: the points as read and the pose, two
// FNV-1a hashes for 128 bits, stamped as an RFC 9562 version 8 (custom) UUID.
ScanId contentScanId(const PointCloud& cloud, const Pose& T_WS) {
  Fnv64 a(0xcbf29ce484222325ull), b(0x84222325cbf29ce4ull);
  for (Fnv64* h : {&a, &b}) {
    for (int k = 0; k < 3; ++k) h->add(T_WS.translation_m[k]);
    for (int k = 0; k < 4; ++k) h->add(T_WS.rotation.coeffs()[k]);
    for (const auto& p : cloud.points_s) h->add(p);
  }
  std::array<std::uint8_t, 16> bytes{};
  for (int k = 0; k < 8; ++k) {
    bytes[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(a.value() >> (8 * k));
    bytes[static_cast<std::size_t>(8 + k)] = static_cast<std::uint8_t>(b.value() >> (8 * k));
  }
  bytes[6] = static_cast<std::uint8_t>((bytes[6] & 0x0f) | 0x80);
  bytes[8] = static_cast<std::uint8_t>((bytes[8] & 0x3f) | 0x80);
  return ScanId(bytes);
}

}  // namespace

std::filesystem::path csaPosePathFor(const std::filesystem::path& points) {
  std::filesystem::path p = points;
  p.replace_extension(".gt");
  return p;
}

std::filesystem::path sidecarPathFor(const std::filesystem::path& points) {
  std::filesystem::path p = points;
  p.replace_extension(".json");
  return p;
}

Result<Scan> loadScanFiles(const std::filesystem::path& points,
                           const std::optional<std::filesystem::path>& sidecar) {
  Scan scan;
  scan.meta.T_WS = Pose::identity();
  // The pose from outside the point file, which LAS needs and PCD yields to.
  std::optional<Pose> given;
  bool csa = false;
  if (sidecar) {
    TA_ASSIGN_OR_RETURN(const std::string json, formats::readFileBytes(*sidecar, kMaxSidecarBytes));
    Result<ScanMeta> meta = formats::parseSidecar(json);
    if (!meta.ok()) {
      // Say which file, keeping the field ("pose.q").
      Error error = std::move(meta).takeError();
      error.where = sidecar->string() + ": " + error.where;
      return error;
    }
    scan.meta = std::move(meta).value();
    given = scan.meta.T_WS;
  } else if (const auto gt = csaPosePathFor(points); gt != points && fileExists(gt)) {
    TA_ASSIGN_OR_RETURN(scan.meta.T_WS, loadCsaPose(gt));
    given = scan.meta.T_WS;
    csa = true;
  }
  // Errors name the file.
  TA_ASSIGN_OR_RETURN(formats::PointFile file, formats::readPointFile(points, given));
  scan.cloud = std::move(file.cloud);
  if (!given && file.T_WS) scan.meta.T_WS = *file.T_WS;
  if (csa) {
    scan.meta.rover_id = "csa";
    scan.meta.captured_at_ms = 0;
    scan.meta.scan_id = contentScanId(scan.cloud, scan.meta.T_WS);
  }
  return scan;
}

Result<Scan> loadScanForIngest(const std::filesystem::path& points) {
  const std::filesystem::path sidecar = sidecarPathFor(points);
  if (fileExists(sidecar)) return loadScanFiles(points, sidecar);
  if (fileExists(csaPosePathFor(points))) return loadScanFiles(points, std::nullopt);
  return Error::notFound(sidecar.string(), "no sidecar (nor a CSA pose " +
                                               csaPosePathFor(points).filename().string() +
                                               ") beside the point file");
}

Result<std::vector<std::filesystem::path>> collectScanFiles(
    const std::vector<std::filesystem::path>& paths) {
  std::vector<std::filesystem::path> out;
  for (const auto& path : paths) {
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(status))
      return Error::notFound(path.string(), "no such file or folder");
    if (!std::filesystem::is_directory(status)) {
      out.push_back(path);
      continue;
    }
    std::vector<std::filesystem::path> found;
    for (const auto& entry : std::filesystem::directory_iterator(path, ec)) {
      if (!entry.is_regular_file()) continue;
      if (!formats::pointFormatFromPath(entry.path()).ok()) continue;
      if (!fileExists(sidecarPathFor(entry.path())) && !fileExists(csaPosePathFor(entry.path())))
        continue;
      found.push_back(entry.path());
    }
    if (ec) return Error::io(path.string(), ec.message());
    if (found.empty()) {
      return Error::notFound(path.string(),
                             "no scans here (point files with a .json sidecar or a CSA .gt "
                             "pose beside them)");
    }
    std::sort(found.begin(), found.end());
    out.insert(out.end(), found.begin(), found.end());
  }
  return out;
}

}  // namespace ta::tools
