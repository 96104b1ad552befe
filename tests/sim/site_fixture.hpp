#pragma once
// The default simulated site, built once per test binary (a build takes about half a second).

#include "ta/sim/site.hpp"

namespace ta::test {

inline const ta::sim::Site& defaultSite() {
  static const ta::sim::Site site = ta::sim::Site::build(ta::sim::SiteParams{}).value();
  return site;
}

}  // namespace ta::test
