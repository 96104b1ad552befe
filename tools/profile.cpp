// `atlas profile set|show|list|delete --db ATLAS`: the atlas's named rover profiles
// (schema/0011), the limits cost maps and routes take with profile=NAME.

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "command.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct ProfileOptions {
  std::string db;
  std::string name;
  std::optional<double> max_slope_deg, max_step_m, max_roughness_m, radius_m, height_m, wheel_m;
};

void printProfile(const storage::NamedProfile& n) {
  const traverse::RoverProfile& p = n.profile;
  std::printf(
      "%s: max_slope_deg %g, max_step_m %g, max_roughness_m %g, radius_m %g, height_m %g, "
      "wheel_m %g (version %lld)\n",
      n.name.c_str(), p.max_slope_deg, p.max_step_m, p.max_roughness_m, p.radius_m, p.height_m,
      p.wheel_m, static_cast<long long>(n.version));
}

// Flags (and errors) spelled as the CLI spells them: "profile.max_slope_deg"
// is --max-slope-deg.
Error flagError(Error e) {
  if (e.where.rfind("profile.", 0) == 0) {
    std::string flag = "--" + e.where.substr(8);
    for (char& c : flag)
      if (c == '_') c = '-';
    e.where = flag;
  } else if (e.where == "profile") {
    e.where = "NAME";
  }
  return e;
}

int runProfileSet(const ProfileOptions& o) {
  auto atlas = storage::Atlas::open(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  // An edit keeps the values of the flags it leaves out; a new profile
  // needs every limit but --wheel-m.
  traverse::RoverProfile p;
  auto stored = (*atlas)->profile(o.name);
  if (stored.ok()) {
    p = stored->profile;
  } else if (stored.error().code != ErrorCode::kNotFound) {
    return reportError(flagError(stored.error()));
  } else {
    const std::pair<const char*, const std::optional<double>*> required[] = {
        {"--max-slope-deg", &o.max_slope_deg},
        {"--max-step-m", &o.max_step_m},
        {"--max-roughness-m", &o.max_roughness_m},
        {"--radius-m", &o.radius_m},
        {"--height-m", &o.height_m}};
    for (const auto& [flag, value] : required)
      if (!*value)
        return reportError(
            Error::invalid(flag, "required for a new profile ('" + o.name + "' is not stored)"));
  }
  p.max_slope_deg = o.max_slope_deg.value_or(p.max_slope_deg);
  p.max_step_m = o.max_step_m.value_or(p.max_step_m);
  p.max_roughness_m = o.max_roughness_m.value_or(p.max_roughness_m);
  p.radius_m = o.radius_m.value_or(p.radius_m);
  p.height_m = o.height_m.value_or(p.height_m);
  p.wheel_m = o.wheel_m.value_or(p.wheel_m);
  auto written = (*atlas)->setProfile(o.name, p);
  if (!written.ok()) return reportError(flagError(written.error()));
  printProfile(*written);
  return 0;
}

int runProfileShow(const ProfileOptions& o) {
  auto atlas = storage::Atlas::open(o.db, {.create = false, .read_only = true});
  if (!atlas.ok()) return reportError(atlas.error());
  if (!o.name.empty()) {
    auto one = (*atlas)->profile(o.name);
    if (!one.ok()) return reportError(flagError(one.error()));
    printProfile(*one);
    return 0;
  }
  auto all = (*atlas)->profiles();
  if (!all.ok()) return reportError(all.error());
  for (const storage::NamedProfile& p : *all) printProfile(p);
  return 0;
}

int runProfileDelete(const ProfileOptions& o) {
  auto atlas = storage::Atlas::open(o.db, {.create = false});
  if (!atlas.ok()) return reportError(atlas.error());
  auto gone = (*atlas)->deleteProfile(o.name);
  if (!gone.ok()) return reportError(flagError(gone.error()));
  std::printf("deleted %s (version %lld)\n", gone->name.c_str(),
              static_cast<long long>(gone->version));
  return 0;
}

}  // namespace

void addProfileCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* app = root.add_subcommand(
      "profile", "Named rover profiles: the limits cost maps and routes take (profile=NAME)");
  app->require_subcommand(1);
  {
    auto o = std::make_shared<ProfileOptions>();
    CLI::App* set = app->add_subcommand(
        "set", "Make or edit a profile; an edit keeps the limits it does not name");
    set->add_option("NAME", o->name, "The profile's name: [A-Za-z0-9_.-], 1 to 64")->required();
    set->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    set->add_option("--max-slope-deg", o->max_slope_deg,
                    "Steepest ground stood on, degrees, (0, 60] [max_slope_deg]");
    set->add_option("--max-step-m", o->max_step_m,
                    "Highest step a wheel climbs, metres, (0, 2] [max_step_m]");
    set->add_option("--max-roughness-m", o->max_roughness_m,
                    "Largest distance of the floor from its plane, metres, (0, 2] "
                    "[max_roughness_m]");
    set->add_option("--radius-m", o->radius_m,
                    "Footprint radius, metres, [0.2, 5]: lethal cells grow by it [radius_m]");
    set->add_option("--height-m", o->height_m,
                    "Height needed under a ceiling, metres, (0, 10] [height_m]");
    set->add_option("--wheel-m", o->wheel_m,
                    "Span a step is measured over, metres, [0.1, 2]; default 0.3 [wheel_m]");
    set->callback([o, &runner] { runner = [o] { return runProfileSet(*o); }; });
  }
  {
    auto o = std::make_shared<ProfileOptions>();
    CLI::App* del = app->add_subcommand(
        "delete", "Delete a profile (not the shipped 'default'); requests naming it are refused");
    del->add_option("NAME", o->name, "The profile's name")->required();
    del->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    del->callback([o, &runner] { runner = [o] { return runProfileDelete(*o); }; });
  }
  for (const char* verb : {"show", "list"}) {
    auto o = std::make_shared<ProfileOptions>();
    const bool show = std::string_view(verb) == "show";
    CLI::App* sub = app->add_subcommand(
        verb, show ? "One profile, or every profile without NAME" : "Every profile, by name");
    if (show) sub->add_option("NAME", o->name, "The profile's name");
    sub->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    sub->callback([o, &runner] { runner = [o] { return runProfileShow(*o); }; });
  }
}

}  // namespace ta::tools
