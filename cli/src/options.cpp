#include "ta/cli/options.hpp"

#include <cctype>

namespace ta::cli {

void throwUsage(const std::string& flag, const std::string& detail, const Program& program) {
  throw CLI::ParseError(std::string(program.name) + ": " + flag + ": " + detail, 2);
}

std::string envNameFor(const Program& program, const std::string& flag) {
  if (!*program.env_prefix) return {};
  std::string out = program.env_prefix;
  for (const char c : flag.substr(flag.find_first_not_of('-'))) {
    out += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return out;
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

}  // namespace ta::cli
