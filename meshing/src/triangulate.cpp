#include "ta/meshing/triangulate.hpp"

namespace ta {

Status validateCropParams(const CropParams& params, const std::string& where) {
  (void)params;
  (void)where;
  return {};
}

Result<Triangulation> triangulateScan(const PointCloud& cloud, const CropParams& params) {
  (void)cloud;
  (void)params;
  return Error::unsupported("triangulate", "not built yet");
}

}  // namespace ta
