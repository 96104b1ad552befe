#pragma once
// Storage code outside atlas.cpp/submaps.cpp/scans.cpp that works on the
// atlas's connections (compact.cpp, report_data.cpp). Private to storage.

#include "atlas_impl.hpp"

namespace ta::storage {

struct AtlasAccess {
  static Atlas::Impl& impl(Atlas& atlas) { return *atlas.impl_; }
};

}  // namespace ta::storage
