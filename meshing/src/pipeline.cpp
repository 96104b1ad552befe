#include "ta/meshing/pipeline.hpp"

namespace ta {

Status validateMeshingParams(const MeshingParams& params) {
  (void)params;
  return {};
}

Result<MeshedScan> meshScan(const Scan& scan, const MeshingParams& params) {
  (void)scan;
  (void)params;
  return Error::unsupported("meshScan", "not built yet");
}

}  // namespace ta
