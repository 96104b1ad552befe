#pragma once
// The scan vocabulary shared by every module: a point cloud in the sensor
// frame, the sensor that took it, and the metadata that travels with it
// (the "sidecar").

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/colour.hpp"
#include "ta/core/ids.hpp"
#include "ta/core/pose.hpp"

namespace ta {

// Points in the sensor frame S, metres. float keeps sub-10-micrometre
// precision out to the 50 m range and halves memory for 2M-point scans.
struct PointCloud {
  std::vector<Eigen::Vector3f> points_s;
  std::vector<float> intensity;  // empty, or one value per point
  std::vector<Rgb> colour;       // empty, or one per point, channels below 2^colour_bits
  int colour_bits = 0;           // 8 or 16 with a colour, else 0

  std::size_t size() const { return points_s.size(); }
  bool hasIntensity() const { return !intensity.empty(); }
  bool hasColour() const { return !colour.empty(); }
};

struct SensorInfo {
  std::string model = "ilris-3d";
  double mast_height_m = 0.5;  // sensor origin above the rover's ground
  double hfov_deg = 40.0;      // 360 for a pan scan
  double vfov_deg = 40.0;
  double max_range_m = 50.0;
};

// The three terrain classes of the source work (DESIGN.md "Classification").
enum class TerrainClass : std::uint8_t { kFlat = 0, kHill = 1, kObstacles = 2 };
inline constexpr int kTerrainClassCount = 3;
const char* terrainClassName(TerrainClass c);
Result<TerrainClass> parseTerrainClass(const std::string& name, const std::string& where);

// Ground truth that the simulator knows about a scan; absent for real scans.
struct ScanTruth {
  TerrainClass terrain_class = TerrainClass::kFlat;
  double fraction[kTerrainClassCount] = {0, 0, 0};  // share of visible area per class
};

struct ScanMeta {
  ScanId scan_id;
  std::string rover_id;
  std::int64_t captured_at_ms = 0;  // Unix epoch, UTC
  Pose T_WS;
  SensorInfo sensor;
  std::optional<ScanTruth> truth;
};

struct Scan {
  ScanMeta meta;
  PointCloud cloud;
};

// Checks ranges and finiteness of the sensor info (field names under `where`).
Status validateSensorInfo(const SensorInfo& sensor, const std::string& where = "sensor");

}  // namespace ta
