#pragma once
// The meshing pipeline's statistics and stage report as JSON.

#include <string>

#include "ta/meshing/pipeline.hpp"

namespace ta::formats {

// The statistics and stage report as one JSON object (keys as the struct
// fields, DESIGN.md's names), for `atlas mesh --stats` and logs. Both
// directions of the bound: counts.point_error_m and counts.surface_error_m
// (null when MeshingParams::prove_surface was off), the proof's details
// under decimation.surface_*.
std::string meshingReportJson(const meshing::MeshedScan& meshed);

}  // namespace ta::formats
