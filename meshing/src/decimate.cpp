#include "ta/meshing/decimate.hpp"

namespace ta {

Status validateDecimationParams(const DecimationParams& params, const std::string& where) {
  (void)params;
  (void)where;
  return {};
}

Result<DecimationReport> decimate(Mesh& mesh, const DecimationParams& params) {
  (void)mesh;
  (void)params;
  return Error::unsupported("decimate", "not built yet");
}

}  // namespace ta
