// Rover profiles' checks (profile.hpp).
#include "ta/traverse/profile.hpp"

#include <cmath>
#include <sstream>

namespace ta::traverse {

namespace {

Status checkRange(double value, double lo, bool lo_open, double hi, const std::string& where,
                  const char* field, const char* unit) {
  const bool above = lo_open ? value > lo : value >= lo;
  if (std::isfinite(value) && above && value <= hi) return {};
  std::ostringstream s;
  s << "must be a number in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] " << unit
    << ", not " << value;
  return Error::invalid(where + "." + field, s.str());
}

}  // namespace

Status validateProfile(const RoverProfile& p, const std::string& where) {
  TA_RETURN_IF_ERROR(checkRange(p.max_slope_deg, 0, true, 60, where, "max_slope_deg", "deg"));
  TA_RETURN_IF_ERROR(checkRange(p.max_step_m, 0, true, 2, where, "max_step_m", "m"));
  TA_RETURN_IF_ERROR(checkRange(p.max_roughness_m, 0, true, 2, where, "max_roughness_m", "m"));
  TA_RETURN_IF_ERROR(checkRange(p.radius_m, 0.2, false, 5, where, "radius_m", "m"));
  TA_RETURN_IF_ERROR(checkRange(p.height_m, 0, true, 10, where, "height_m", "m"));
  TA_RETURN_IF_ERROR(checkRange(p.wheel_m, 0.1, false, 2, where, "wheel_m", "m"));
  return {};
}

Status validateProfileName(std::string_view name, const std::string& where) {
  if (name.empty() || name.size() > 64)
    return Error::invalid(where, "a profile name has 1 to 64 characters");
  if (name.front() == '.') return Error::invalid(where, "a profile name may not start with '.'");
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return Error::invalid(where, "a profile name holds only A-Z a-z 0-9 _ . -");
  }
  return {};
}

}  // namespace ta::traverse
