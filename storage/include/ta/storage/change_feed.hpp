#pragma once
// What other writers of the atlas committed, as it happens: the notices that
// wake long polls and free cache entries in every server of one atlas.
//
// A notice names what changed: "scans:<row id>" or "submaps:<id>" for a row
// of those tables, the table's name for the others ("site", "dem",
// "dem_tiles", "api_tokens", "rover_profiles", "class_models",
// "graph_edges", "scan_points", "submap_meshes", "submap_levels",
// "submap_heights"), and kAnyChange when the feed may have missed some (its
// connection was lost and is back). A notice is a hint to look again, never
// the state: every answer is still decided by what the database holds, and
// a notice may come for a change a reader already saw, or twice.
//
// Where they come from: on PostgreSQL, triggers (schema/pg/0015) send them
// with pg_notify inside the writing transaction, so they are delivered when
// it commits, never when it rolls back, to every process that listens,
// whichever process wrote (atlasd, `atlas worker`, the offline tools). On
// SQLite, the Atlas's own writer connection collects them and tells this
// process after each commit; other processes writing the same file are not
// heard (readers poll for them at an interval).

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::storage {

// The notice that says anything may have changed.
inline constexpr std::string_view kAnyChange = "*";

// True when `notice` may concern what `topic` names: the same name, a row
// of the table `topic` names ("scans" covers "scans:12"), or kAnyChange.
bool noticeCovers(std::string_view notice, std::string_view topic);

// The notice a submap's change sends ("submaps:<id>").
std::string submapNotice(SubmapId id);

// The application_name of a feed's PostgreSQL connection (pg_stat_activity).
inline constexpr std::string_view kChangeFeedApplication = "terrain-atlas change feed";

struct ChangeFeedOptions {
  // After a lost connection, the first wait before connecting again; each
  // failure doubles it, up to max_backoff.
  std::chrono::milliseconds first_backoff{100};
  std::chrono::milliseconds max_backoff{5000};
  // A connection that has been silent this long is asked a round trip, so
  // one lost without a word (a network gone) is found and replaced.
  std::chrono::milliseconds idle_check{10000};
};

class ChangeFeed {
 public:
  // Called with each notice. On PostgreSQL on the feed's own thread, on
  // SQLite on the thread that committed (inside the atlas's writer lock):
  // it must be quick and must not call the atlas.
  using Listener = std::function<void(std::string_view notice)>;

  // Starts listening to `atlas` (which must outlive the feed). On
  // PostgreSQL: a connection of its own that LISTENs, waiting on its socket;
  // when the connection is lost it connects again with backoff and then
  // tells kAnyChange. On SQLite: the atlas's own commits. Errors: the
  // first connection's (kIo when the server cannot be reached); a read-only
  // SQLite atlas is kInvalid (it commits nothing to hear).
  static Result<std::unique_ptr<ChangeFeed>> start(Atlas& atlas, Listener listener,
                                                   ChangeFeedOptions options = {});
  // Stops listening: once it returns the listener is never called again.
  ~ChangeFeed();
  ChangeFeed(const ChangeFeed&) = delete;
  ChangeFeed& operator=(const ChangeFeed&) = delete;

  // Notices heard so far, and times the connection was made again after a
  // loss (0 on SQLite).
  std::uint64_t heard() const;
  std::uint64_t reconnects() const;

  struct Impl;

 private:
  explicit ChangeFeed(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::storage
