#pragma once
// The meshing pipeline's options, declared once for every command line that
// meshes: `atlas mesh`, `atlas ingest` and atlasd. Same flags, help, defaults
// (the parameter structs' own) and checks in each.

#include <CLI/CLI.hpp>
#include <string>

#include "ta/cli/options.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/storage/ingest.hpp"

namespace ta::cli {

// Declares --target-ratio, --max-error-m, the crop, shadow and statistics
// options and --prove-surface / --no-prove-surface on `app`, bound to `params`, their fields (after
// field_prefix) recorded in `flags`.
void addMeshingOptions(CLI::App& app, FlagTable& flags, meshing::MeshingParams& params,
                       const std::string& field_prefix = "", const Program& program = kAtlas);

// What an ingest runs with (`atlas ingest`, atlasd's meshing pool): the
// meshing options above (fields "meshing.*"), --quantization-share,
// --max-attempts, --lease-s and --levels / --no-levels, bound to `params`. Ranges are storage's:
// onFlag(flags, validateIngestParams(params).error()) names the flag.
void addIngestOptions(CLI::App& app, FlagTable& flags, storage::IngestParams& params,
                      const Program& program = kAtlas);

}  // namespace ta::cli
