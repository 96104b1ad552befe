// Traversability: the physics-based per-cell classes scored against the
// simulator's per-cell truth on a site nobody tuned them on
// (tests/support/physics_class_score.hpp). Figures in docs/BENCHMARKS.md.
//
//   traverse_bench [--spacing-m 6] [--points 60000]
//                  [--default-site | --first-check-site | --fresh-site | --blind-site]
//                  [--why]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "support/physics_class_score.hpp"

int main(int argc, char** argv) {
  double spacing_m = 6;
  bool default_site = false, first_site = false, fresh_site = false, blind_site = false,
       why = false;
  std::size_t points = 60000;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--default-site") == 0) default_site = true;
    if (std::strcmp(argv[i], "--first-check-site") == 0) first_site = true;
    if (std::strcmp(argv[i], "--fresh-site") == 0) fresh_site = true;
    if (std::strcmp(argv[i], "--blind-site") == 0) blind_site = true;
    if (std::strcmp(argv[i], "--why") == 0) why = true;
  }
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--spacing-m") == 0)
      spacing_m = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--points") == 0)
      points = std::strtoul(argv[i + 1], nullptr, 10);
  }
  const auto site = ta::sim::Site::build(default_site ? ta::sim::SiteParams{}
                                         : first_site ? ta::physics_score::firstCheckSite()
                                         : fresh_site ? ta::physics_score::freshSite()
                                         : blind_site ? ta::physics_score::blindSite()
                                                      : ta::physics_score::untunedSite());
  if (!site.ok()) {
    std::fprintf(stderr, "traverse_bench: %s\n", site.error().message().c_str());
    return 1;
  }
  const auto poses = ta::physics_score::latticePoses(*site, spacing_m);
  const ta::physics_score::Score s = ta::physics_score::scorePhysicsClasses(*site, poses, points);
  std::printf("physics classes, site seed %llu: %zu scans every %.1f m, %zu points each\n",
              static_cast<unsigned long long>(site->params().seed), s.scans, spacing_m, points);
  std::printf("  %zu observed 2 m cells, %.1f %% correct\n", s.observed, 100 * s.accuracy());
  const char* names[] = {"flat", "hill", "obstacles"};
  std::printf("  truth \\ class   flat   hill  obstacles\n");
  for (int t = 0; t < 3; ++t)
    std::printf("  %-13s %6zu %6zu %6zu\n", names[t], s.confusion[t][0], s.confusion[t][1],
                s.confusion[t][2]);
  std::printf(
      "  learned cell classes (default model) on the same scans: %zu cells, %.1f %% correct\n",
      s.learned_observed, 100 * s.learnedAccuracy());
  for (int t = 0; t < 3; ++t)
    std::printf("  %-13s %6zu %6zu %6zu\n", names[t], s.learned_confusion[t][0],
                s.learned_confusion[t][1], s.learned_confusion[t][2]);
  if (why)
    for (const auto& c : s.cells)
      if (c.truth != c.got)
        std::printf(
            "  cell (%4.0f, %4.0f) truth %d class %d rise %.3f slope %.1f truth slope %.1f rock "
            "%.2f m tall %.2f m\n",
            c.x0_m, c.y0_m, c.truth, c.got, c.rise_m, c.slope_deg, c.truth_slope_deg,
            c.largest_rock_m, c.tallest_rock_m);
  return 0;
}
