#include "ta/meshing/triangulate.hpp"
