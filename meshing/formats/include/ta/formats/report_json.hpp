#pragma once
// The meshing pipeline's statistics and stage report as JSON.

#include <string>

#include "ta/meshing/pipeline.hpp"

namespace ta::formats {

// The statistics and stage report as one JSON object (keys as the struct
// fields, DESIGN.md's names), for `atlas mesh --stats` and logs.
std::string meshingReportJson(const meshing::MeshedScan& meshed);

}  // namespace ta::formats
