#pragma once
// ta::Mesh into draco::Mesh, for the storage sources that hand meshes to
// Draco (the codec, GLB). Private to storage, like every Draco type.

#include "draco/mesh/mesh.h"
#include "ta/core/mesh.hpp"

namespace ta::storage {

// Fills `out` (draco::Mesh can be neither copied nor moved) with the
// mesh's float positions as one POSITION attribute and its triangles.
// Precondition: validateForDraco(mesh) passes.
void fillDraco(const Mesh& mesh, draco::Mesh& out);

}  // namespace ta::storage
