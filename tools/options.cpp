#include "options.hpp"

namespace ta::tools {

void throwUsage(const std::string& flag, const std::string& detail) {
  throw CLI::ParseError("atlas: " + flag + ": " + detail, 2);
}

std::string firstName(const std::string& names) {
  return names.substr(0, names.find(','));
}

Error onFlag(const FlagTable& flags, Error error) {
  for (const auto& [field, flag] : flags) {
    if (error.where == field) {
      error.detail += " (" + field + ")";
      error.where = flag;
      break;
    }
  }
  return error;
}

}  // namespace ta::tools
