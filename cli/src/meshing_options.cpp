#include "ta/cli/meshing_options.hpp"

namespace ta::cli {

void addMeshingOptions(CLI::App& app, FlagTable& flags, meshing::MeshingParams& p,
                       const std::string& prefix, const Program& program) {
  addNumber(app, flags, "--target-ratio", prefix + "decimation.target_ratio",
            p.decimation.target_ratio, "Fraction of the vertices to remove, [0, 1)", program);
  addNumber(app, flags, "--max-error-m", prefix + "decimation.max_error_m",
            p.decimation.max_error_m,
            "The bound: every retained point within this distance of the final mesh, m", program);
  addNumber(app, flags, "--max-range-m", prefix + "crop.max_range_m", p.crop.max_range_m,
            "Drop points farther than this, m (the sensor's max_range_m wins when smaller)",
            program);
  addNumber(app, flags, "--max-range-jump", prefix + "shadow.max_range_jump",
            p.shadow.max_range_jump, "Shadow filter: range jump over range times angular size",
            program);
  addNumber(app, flags, "--max-incidence-deg", prefix + "shadow.max_incidence_deg",
            p.shadow.max_incidence_deg,
            "Shadow filter: largest angle between a triangle's normal and the sensor ray, deg",
            program);
  addNumber(app, flags, "--max-edge-factor", prefix + "shadow.max_edge_factor",
            p.shadow.max_edge_factor,
            "Shadow filter: longest angular edge over the scan's typical angular spacing", program);
  addNumber(app, flags, "--slope-bin-deg", prefix + "statistics.slope_bin_deg",
            p.statistics.slope_bin_deg, "Slope histogram bin width, deg; must divide 90", program);
  addNumber(app, flags, "--effective-range-drop", prefix + "statistics.effective_range_drop",
            p.statistics.effective_range_drop,
            "Farthest retained points set aside for effective_range_m", program);
  // A switch both ways, so the flag keeps meaning something whichever
  // default MeshingParams holds.
  app.add_flag("--prove-surface,!--no-prove-surface", p.prove_surface,
               std::string("Prove direction (b) of the bound too (every point of the final "
                           "surface within --max-error-m of the full-resolution one) and report "
                           "it as surface_error_m; default ") +
                   (p.prove_surface ? "on" : "off"));
  addNumber(app, flags, "--surface-refine-rounds", prefix + "surface_refine_rounds",
            p.surface_refine_rounds,
            "Rounds refining the proven surface_error_m toward the largest distance attained "
            "(0: the bound as proven; 8: within 0.5 mm of it on 31k-point scans, for a fifth to "
            "two thirds more time); "
            "the mesh is the same for any count",
            program);
}

void addIngestOptions(CLI::App& app, FlagTable& flags, storage::IngestParams& params,
                      const Program& program) {
  addMeshingOptions(app, flags, params.meshing, "meshing.", program);
  addNumber(app, flags, "--quantization-share", "quantization_share", params.quantization_share,
            "Share of --max-error-m left to Draco position quantization, (0, 0.5]", program);
  addNumber(app, flags, "--max-attempts", "max_attempts", params.max_attempts,
            "Claims of one scan (crashes included) before it is failed", program);
  addNumber(app, flags, "--lease-s", "lease_s", params.lease_s,
            "How long a claimed scan stays this process's without a renewal (renewed every "
            "third of it while the scan meshes); a process that dies loses its scans to the "
            "other workers once it ends",
            program);
  app.add_flag("--levels,!--no-levels", params.levels,
               std::string("Make the atlas's levels of detail for each scan (`atlas levels`); "
                           "--no-levels makes none; default ") +
                   (params.levels ? "on" : "off"));
}

}  // namespace ta::cli
