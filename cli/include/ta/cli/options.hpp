#pragma once
// Numeric command-line options, shared by `atlas` and atlasd (the ta_cli
// library: tools and server may not depend on each other, and storage is no
// place for CLI11). Each is checked in two places, each once:
// a validator on the option rejects text that is not a number of its type at
// parse time; ranges are checked by the library's own validate* functions,
// whose field paths ("lidar.noise_sigma_m") onFlag maps back to the flag that
// set them. Both kinds of error exit with 2 and name the flag.

#include <CLI/CLI.hpp>
#include <charconv>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::cli {

// Field path ("lidar.noise_sigma_m") -> the flag that sets it ("--noise-m"),
// in declaration order.
using FlagTable = std::vector<std::pair<std::string, std::string>>;

// Whose command line an option is on: the name its usage errors start with,
// and the prefix of the environment variable that may also set it (none when
// empty): "ATLASD_" makes --max-error-m readable from ATLASD_MAX_ERROR_M.
struct Program {
  const char* name = "atlas";
  const char* env_prefix = "";
};
inline constexpr Program kAtlas{"atlas", ""};
inline constexpr Program kAtlasd{"atlasd", "ATLASD_"};

// Rejects a value at parse time: throws a CLI::ParseError whose message is
// "<program>: <flag>: <detail>" and whose exit code is 2. Meant for
// validators: CLI11 turns what a validator returns into its own exit code,
// but passes a ParseError with ours through to main.
[[noreturn]] void throwUsage(const std::string& flag, const std::string& detail,
                             const Program& program = kAtlas);

// The environment variable of `flag` for `program`: env_prefix, then the
// flag without its dashes, upper case, '-' as '_' ("" without a prefix).
std::string envNameFor(const Program& program, const std::string& flag);

// True when all of `text` is one number of type T: digits only for unsigned
// integers (CLI11 alone would wrap "-3" to 2^64 - 3), a plain decimal or
// exponent form for reals. Empty text, signs on integers, and trailing
// characters are rejected.
template <typename T>
bool parsesAs(std::string_view text) {
  if (text.empty()) return false;
  T value{};
  const char* end = text.data() + text.size();
  if constexpr (std::is_integral_v<T>) {
    if (text.front() < '0' || text.front() > '9') return false;
    const auto [ptr, ec] = std::from_chars(text.data(), end, value);
    return ec == std::errc() && ptr == end;
  } else {
    const auto [ptr, ec] = std::from_chars(text.data(), end, value, std::chars_format::general);
    return ec == std::errc() && ptr == end;
  }
}

// What parsesAs<T> accepts, for the end of "'<text>' is not <words>".
template <typename T>
const char* typeWords() {
  if constexpr (std::is_integral_v<T>) return "a whole number >= 0";
  return "a number";
}

// The first of CLI11's comma-separated option names ("--noise-m,--noise-sigma-m"
// -> "--noise-m"): the one errors use.
std::string firstName(const std::string& names);

// Declares on `app` a numeric option `names` (CLI11 syntax) bound to `target`,
// whose current value is the default shown in --help; `field` is appended to
// the help and recorded in `flags` as set by the first name. The last of
// repeated uses wins; text that parsesAs<T> rejects throws via throwUsage.
// With a program's env_prefix, envNameFor(program, first name) sets it too.
// Returns the option for further settings.
template <typename T>
CLI::Option* addNumber(CLI::App& app, FlagTable& flags, const std::string& names,
                       const std::string& field, T& target, const std::string& help,
                       const Program& program = kAtlas) {
  const std::string flag = firstName(names);
  flags.emplace_back(field, flag);
  CLI::Option* option =
      app.add_option(names, target, help + " [" + field + "]")
          ->capture_default_str()
          ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
          ->check(
              [flag, program](const std::string& text) -> std::string {
                if (!parsesAs<T>(text))
                  throwUsage(flag, "'" + text + "' is not " + typeWords<T>(), program);
                return {};
              },
              "", "");
  if (*program.env_prefix) option->envname(envNameFor(program, flag));
  return option;
}

// Returns `error` with `where` replaced by the flag that sets that field and
// " (<field>)" appended to `detail`, so the message names both; an error on a
// field no flag sets comes back unchanged.
Error onFlag(const FlagTable& flags, Error error);

}  // namespace ta::cli
