#include "ta/meshing/mesh.hpp"
