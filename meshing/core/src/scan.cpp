#include "ta/core/scan.hpp"

#include <cmath>

#include "ta/core/bounds.hpp"

namespace ta {

const char* terrainClassName(TerrainClass c) {
  switch (c) {
    case TerrainClass::kFlat:
      return "flat";
    case TerrainClass::kHill:
      return "hill";
    case TerrainClass::kObstacles:
      return "obstacles";
  }
  return "flat";
}

Result<TerrainClass> parseTerrainClass(const std::string& name, const std::string& where) {
  if (name == "flat") return TerrainClass::kFlat;
  if (name == "hill") return TerrainClass::kHill;
  if (name == "obstacles") return TerrainClass::kObstacles;
  return Error::invalid(where, "unknown terrain class '" + name + "' (flat, hill, obstacles)");
}

Status validateSensorInfo(const SensorInfo& s, const std::string& where) {
  auto bad = [&](const char* field, const char* what) {
    return Error::invalid(where + "." + field, what);
  };
  if (s.model.empty() || s.model.size() > 64) return bad("model", "must be 1 to 64 characters");
  if (!std::isfinite(s.mast_height_m) || s.mast_height_m < 0 || s.mast_height_m > 10) {
    return bad("mast_height_m", "must be within [0, 10] m");
  }
  // A field of view under 0.01 deg is no scanner, and would make the
  // coverage statistics divide by next to nothing.
  if (!std::isfinite(s.hfov_deg) || s.hfov_deg < 0.01 || s.hfov_deg > 360) {
    return bad("hfov_deg", "must be within [0.01, 360] degrees");
  }
  if (!std::isfinite(s.vfov_deg) || s.vfov_deg < 0.01 || s.vfov_deg > 180) {
    return bad("vfov_deg", "must be within [0.01, 180] degrees");
  }
  if (!std::isfinite(s.max_range_m) || s.max_range_m <= 0 || s.max_range_m > kMaxSensorRangeM) {
    // The crop drops every point past max_range_m, so this bounds every
    // sensor-frame point that reaches a mesh.
    return bad("max_range_m", "must be within (0, 10000] m");
  }
  return {};
}

}  // namespace ta
