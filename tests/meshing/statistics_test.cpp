#include "ta/meshing/statistics.hpp"
