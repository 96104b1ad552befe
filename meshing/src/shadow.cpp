#include "ta/meshing/shadow.hpp"

namespace ta {

Status validateShadowParams(const ShadowParams& params, const std::string& where) {
  (void)params;
  (void)where;
  return {};
}

ShadowReport removeShadowTriangles(Mesh& mesh, const ShadowParams& params, std::vector<std::uint32_t>* kept_index) {
  (void)mesh;
  (void)params;
  (void)kept_index;
  return {};
}

}  // namespace ta
