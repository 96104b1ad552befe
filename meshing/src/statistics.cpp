#include "ta/meshing/statistics.hpp"

namespace ta {

Status validateStatisticsParams(const StatisticsParams& params, const std::string& where) {
  (void)params;
  (void)where;
  return {};
}

ScanStatistics computeStatistics(const Mesh& final_mesh, const Mesh& full_mesh, const Pose& T_WS,
                                 const SensorInfo& sensor, const StatisticsParams& params) {
  (void)final_mesh;
  (void)full_mesh;
  (void)T_WS;
  (void)sensor;
  (void)params;
  return {};
}

}  // namespace ta
