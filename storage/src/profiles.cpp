// Named rover profiles (atlas.hpp "Traversability", schema/0011).
#include <string>

#include "atlas_impl.hpp"
#include "ta/core/time.hpp"

namespace ta::storage {
namespace {

constexpr const char* kProfileColumns =
    "name, max_slope_deg, max_step_m, max_roughness_m, radius_m, height_m, wheel_m, version, "
    "updated_at_ms";

NamedProfile profileOf(const Statement& row) {
  NamedProfile p;
  p.name = row.columnText(0);
  p.profile.max_slope_deg = row.columnDouble(1);
  p.profile.max_step_m = row.columnDouble(2);
  p.profile.max_roughness_m = row.columnDouble(3);
  p.profile.radius_m = row.columnDouble(4);
  p.profile.height_m = row.columnDouble(5);
  p.profile.wheel_m = row.columnDouble(6);
  p.version = row.columnInt(7);
  p.updated_at_ms = row.columnInt(8);
  return p;
}

Result<std::optional<NamedProfile>> readProfile(Database& db, std::string_view name) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare(std::string("SELECT ") + kProfileColumns +
                                           " FROM rover_profiles WHERE name = ?"));
  st->bind(1, name);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<NamedProfile>();
  return std::optional<NamedProfile>(profileOf(*st));
}

}  // namespace

Result<std::vector<NamedProfile>> Atlas::profiles() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, r.db().prepare(std::string("SELECT ") + kProfileColumns +
                                               " FROM rover_profiles ORDER BY name"));
  std::vector<NamedProfile> out;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) { out.push_back(profileOf(row)); }));
  return out;
}

Result<NamedProfile> Atlas::profile(std::string_view name) {
  TA_RETURN_IF_ERROR(traverse::validateProfileName(name, "profile"));
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(auto found, readProfile(r.db(), name));
  if (!found)
    return Error::notFound("profile", "no profile named '" + std::string(name) +
                                          "' (atlas profile list, GET /v1/profiles)");
  return std::move(*found);
}

Result<NamedProfile> Atlas::setProfile(std::string_view name,
                                       const traverse::RoverProfile& profile) {
  TA_RETURN_IF_ERROR(traverse::validateProfileName(name, "profile"));
  TA_RETURN_IF_ERROR(traverse::validateProfile(profile));
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(
      Query st, w.db->prepare("INSERT INTO rover_profiles (name, max_slope_deg, max_step_m, "
                              "max_roughness_m, radius_m, height_m, wheel_m, version, "
                              "updated_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?, 1, ?) "
                              "ON CONFLICT (name) DO UPDATE SET "
                              "max_slope_deg = excluded.max_slope_deg, "
                              "max_step_m = excluded.max_step_m, "
                              "max_roughness_m = excluded.max_roughness_m, "
                              "radius_m = excluded.radius_m, height_m = excluded.height_m, "
                              "wheel_m = excluded.wheel_m, version = rover_profiles.version + 1, "
                              "updated_at_ms = excluded.updated_at_ms"));
  st->bind(1, name)
      .bind(2, profile.max_slope_deg)
      .bind(3, profile.max_step_m)
      .bind(4, profile.max_roughness_m)
      .bind(5, profile.radius_m)
      .bind(6, profile.height_m)
      .bind(7, profile.wheel_m)
      .bind(8, nowMs());
  TA_RETURN_IF_ERROR(st->run());
  TA_ASSIGN_OR_RETURN(auto stored, readProfile(*w.db, name));
  if (!stored) return Error::internal("profile", "the profile written is not there");
  TA_RETURN_IF_ERROR(tx.commit());
  return std::move(*stored);
}

Result<NamedProfile> Atlas::deleteProfile(std::string_view name) {
  TA_RETURN_IF_ERROR(traverse::validateProfileName(name, "profile"));
  if (name == "default")
    return Error::conflict("profile",
                           "'default' ships with the atlas and is what a cost map, route or check "
                           "naming no profile uses; edit it with atlas profile set instead");
  NamedProfile gone;
  bool shared = false;
  {
    TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
    Transaction tx(*w.db, Transaction::kImmediate);
    TA_RETURN_IF_ERROR(tx.begun());
    TA_ASSIGN_OR_RETURN(auto found, readProfile(*w.db, name));
    if (!found)
      return Error::notFound("profile", "no profile named '" + std::string(name) +
                                            "' (atlas profile list, GET /v1/profiles)");
    gone = std::move(*found);
    TA_ASSIGN_OR_RETURN(Query del, w.db->prepare("DELETE FROM rover_profiles WHERE name = ?"));
    del->bind(1, name);
    TA_RETURN_IF_ERROR(del->run());
    // Another profile of the same values keeps using the cached costs.
    TA_ASSIGN_OR_RETURN(Query same,
                        w.db->prepare("SELECT count(*) FROM rover_profiles WHERE max_slope_deg = ? "
                                      "AND max_step_m = ? AND max_roughness_m = ? AND radius_m = ? "
                                      "AND height_m = ? AND wheel_m = ?"));
    const traverse::RoverProfile& p = gone.profile;
    same->bind(1, p.max_slope_deg)
        .bind(2, p.max_step_m)
        .bind(3, p.max_roughness_m)
        .bind(4, p.radius_m)
        .bind(5, p.height_m)
        .bind(6, p.wheel_m);
    TA_ASSIGN_OR_RETURN(const bool row, same->step());
    shared = row && same->columnInt(0) > 0;
    TA_RETURN_IF_ERROR(tx.commit());
  }
  if (!shared) dropCachedCosts(gone.profile);
  return gone;
}

}  // namespace ta::storage
