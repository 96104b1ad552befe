#pragma once
// The meshing pipeline's options, declared once for every command that
// meshes (`atlas mesh`, `atlas ingest`).

#include <CLI/CLI.hpp>

#include "options.hpp"
#include "ta/meshing/pipeline.hpp"

namespace ta::tools {

// Declares --target-ratio, --max-error-m, the crop, shadow and statistics
// options on `app`, bound to `params`, their fields recorded in `flags`.
void addMeshingOptions(CLI::App& app, FlagTable& flags, meshing::MeshingParams& params, const std::string& field_prefix = "");

}  // namespace ta::tools
