#include <limits>

#include "ta/meshing/decimate.hpp"

namespace ta {

double measureMaxError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh) {
  (void)mesh;
  return points.empty() ? 0.0 : std::numeric_limits<double>::infinity();
}

}  // namespace ta
