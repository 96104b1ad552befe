#pragma once
// A throwaway PostgreSQL 15 cluster with PostGIS for the tests (issue 24):
// Debian's initdb, postgres and pg_ctl (/usr/lib/postgresql/15/bin) run as
// the package's `postgres` user when the tests run as root (the server
// refuses root), as the test's own user otherwise. Its data folder and Unix
// socket live in a fresh folder under the system temp folder; it listens on
// no TCP port and runs with fsync off. The package's own cluster is never
// touched.
//
// Speed: initdb and CREATE EXTENSION postgis cost about 3 s together, so the
// first cluster a build tree makes is kept, stopped cleanly, as a template
// (TA_PG_TEMPLATE_ROOT, in the build tree; one per PostgreSQL and PostGIS
// version) and later clusters start from a copy of it (about 0.5 s). The
// server is the test process's own child and dies with it (parent-death
// signal), so a crashed test leaves no server behind; its folder is removed
// by the next cluster that starts.

#include <sys/types.h>

#include <filesystem>
#include <string>

namespace ta::test {

// How the server runs. The tests' default trades durability and memory for
// speed (a cluster that is thrown away); a benchmark asks for a server as
// one would run it for an atlas: commits on disk, PostgreSQL's own buffers.
struct PgServerSettings {
  bool durable = false;  // fsync, synchronous_commit and full_page_writes on
  std::string shared_buffers = "16MB";
};

class PgCluster {
 public:
  // Starts a cluster whose database `atlas` has PostGIS. Throws
  // std::runtime_error naming the step that failed (and the tail of the
  // server's log) when it cannot: a test that needs one fails, never skips.
  explicit PgCluster(const PgServerSettings& settings = {});
  // Stops the server (pg_ctl stop -m immediate) and removes its folder.
  ~PgCluster();
  PgCluster(const PgCluster&) = delete;
  PgCluster& operator=(const PgCluster&) = delete;

  // The libpq URL of database `atlas`:
  // postgresql://postgres@/atlas?host=SOCKET_DIR&port=5432.
  const std::string& url() const { return url_; }
  // Creates database `name` (letters, digits and '_'), PostGIS in it, and
  // returns its URL: a test that wants an empty database of its own. Throws
  // std::runtime_error when the server refuses.
  std::string createDatabase(const std::string& name);
  // The folder of the Unix socket (and of the data folder, `data/`).
  const std::filesystem::path& folder() const { return folder_; }
  // The postmaster's pid (its backends are its children).
  pid_t serverPid() const { return server_pid_; }

 private:
  std::string urlOf(const std::string& database) const;
  void startServer();
  void shutdown();

  PgServerSettings settings_;
  std::filesystem::path folder_;
  std::string url_;
  pid_t server_pid_ = -1;
};

// The cluster of this test process, started on first use (each test binary
// shares one; a test takes a database of its own with createDatabase).
// Throws as PgCluster() does, again at every call while it cannot start.
// Call it from the test's main thread: the server dies with the thread that
// started it.
PgCluster& sharedPgCluster();

}  // namespace ta::test
