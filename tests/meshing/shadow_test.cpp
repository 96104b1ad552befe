#include "ta/meshing/shadow.hpp"
