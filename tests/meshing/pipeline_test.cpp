#include "ta/meshing/pipeline.hpp"
