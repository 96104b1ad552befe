#pragma once
// Scans on disk as the tools read them: a point file (.ply, .xyz, .csv,
// .txt) in the sensor frame and its sidecar JSON (sidecar.hpp), by default
// the same path with the extension .json (the simulator's campaign layout).

#include <filesystem>
#include <optional>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::tools {

// Reads a point file and its sidecar. Without a sidecar the scan is its own
// site frame (identity pose, default sensor, nil scan id). Errors name the
// file ("scan_000.json: pose.q").
Result<Scan> loadScanFiles(const std::filesystem::path& points,
                           const std::optional<std::filesystem::path>& sidecar);

// The point files under `paths`: a file stands for itself; a folder for every
// point file directly in it that has a sidecar beside it, by name. Errors: a
// path that does not exist, a folder with no scans (kNotFound).
Result<std::vector<std::filesystem::path>> collectScanFiles(
    const std::vector<std::filesystem::path>& paths);

// points.json for points.ply.
std::filesystem::path sidecarPathFor(const std::filesystem::path& points);

}  // namespace ta::tools
