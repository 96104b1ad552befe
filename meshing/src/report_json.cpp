#include "ta/meshing/pipeline.hpp"

namespace ta {

std::string meshingReportJson(const MeshedScan& meshed) {
  (void)meshed;
  return "{}";
}

}  // namespace ta
