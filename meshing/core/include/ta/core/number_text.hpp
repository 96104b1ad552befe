#pragma once
// Numbers as text, the two ways the project writes them.

#include <string>

namespace ta {

// %.17g: parses back to the same double (ETags, stored settings, exports).
std::string exactNumber(double v);
// %.9g: short, for messages and headers a person reads.
std::string shortNumber(double v);

}  // namespace ta
