#include "ta/meshing/decimate.hpp"
