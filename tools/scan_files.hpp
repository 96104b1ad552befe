#pragma once
// Scans on disk as the tools read them: a point file (PLY, XYZ, PCD, LAS;
// formats/files.hpp) and its sidecar JSON (sidecar.hpp), by default the same
// path with the extension .json (the simulator's campaign layout), or, for
// the CSA Mars-yard dataset's layout, the same path with the extension .gt
// holding the sensor pose T_WS as a 4x4 matrix (readCsaPose).

#include <filesystem>
#include <optional>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::tools {

// Reads a point file and its metadata: the sidecar when one is given;
// otherwise, when a CSA .gt lies beside the points, a scan with that pose,
// the default sensor, rover id "csa", capture time 0 (the dataset keeps
// none) and a scan id from a hash of the points and the pose (so that
// ingesting the same pair twice is the same scan); otherwise the pose the
// point file carries (PCD's VIEWPOINT) or the identity, the default sensor
// and a nil scan id. The points end in the sensor frame: LAS, whose points
// are in the site frame, needs the sidecar's or the .gt's pose. Errors name
// the file ("scan_000.json: pose.q", "scan.gt: gt: line 3").
Result<Scan> loadScanFiles(const std::filesystem::path& points,
                           const std::optional<std::filesystem::path>& sidecar);

// What `atlas ingest` reads for a point file: its sidecar beside it if there
// is one, else its CSA .gt beside it (loadScanFiles). Errors: kNotFound
// naming the sidecar's path when neither is there.
Result<Scan> loadScanForIngest(const std::filesystem::path& points);

// The point files under `paths`: a file stands for itself; a folder for every
// point file directly in it (by extension) that has a sidecar or a CSA .gt
// beside it, by name. Errors: a path that does not exist, a folder with no
// scans (kNotFound).
Result<std::vector<std::filesystem::path>> collectScanFiles(
    const std::vector<std::filesystem::path>& paths);

// points.json for points.ply.
std::filesystem::path sidecarPathFor(const std::filesystem::path& points);

// points.gt for points.xyz: the CSA dataset's pose file.
std::filesystem::path csaPosePathFor(const std::filesystem::path& points);

}  // namespace ta::tools
