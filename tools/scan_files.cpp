#include "scan_files.hpp"

#include <algorithm>
#include <system_error>

#include "ta/formats/files.hpp"
#include "ta/formats/sidecar.hpp"

namespace ta::tools {
namespace {

// A sidecar is a few hundred bytes; anything near this is not one.
constexpr std::uintmax_t kMaxSidecarBytes = std::uintmax_t{1} << 20;

}  // namespace

std::filesystem::path sidecarPathFor(const std::filesystem::path& points) {
  std::filesystem::path p = points;
  p.replace_extension(".json");
  return p;
}

Result<Scan> loadScanFiles(const std::filesystem::path& points,
                           const std::optional<std::filesystem::path>& sidecar) {
  Scan scan;
  scan.meta.T_WS = Pose::identity();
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
  }
  TA_ASSIGN_OR_RETURN(scan.cloud, formats::readPointFile(points));  // errors name the file
  return scan;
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
      if (!std::filesystem::exists(sidecarPathFor(entry.path()))) continue;
      found.push_back(entry.path());
    }
    if (ec) return Error::io(path.string(), ec.message());
    if (found.empty()) {
      return Error::notFound(path.string(),
                             "no scans here (point files with a .json sidecar beside them)");
    }
    std::sort(found.begin(), found.end());
    out.insert(out.end(), found.begin(), found.end());
  }
  return out;
}

}  // namespace ta::tools
