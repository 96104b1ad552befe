// Change notices (storage/change_feed.hpp): what a commit tells, what a
// rollback never does, and a PostgreSQL listener that loses its connection.
#include "ta/storage/change_feed.hpp"

#include <catch2/catch.hpp>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <vector>

#include "atlas_access.hpp"
#include "fixtures.hpp"
#include "pg_database.hpp"

namespace {

using namespace std::chrono_literals;
using ta::storage::ChangeFeed;

// The notices a feed tells, kept in order, and a wait for one of them.
class Heard {
 public:
  ChangeFeed::Listener listener() {
    return [this](std::string_view n) {
      std::lock_guard lock(mu_);
      notices_.emplace_back(n);
      cv_.notify_all();
    };
  }
  // The first notice (from the start of the list) that starts with
  // `prefix`, once one comes; empty when none came in 60 s (never, unless
  // the feed is broken).
  std::string waitFor(const std::string& prefix) {
    std::unique_lock lock(mu_);
    std::string found;
    cv_.wait_for(lock, 60s, [&] {
      for (const auto& n : notices_) {
        if (n.rfind(prefix, 0) == 0) {
          found = n;
          return true;
        }
      }
      return false;
    });
    return found;
  }
  std::vector<std::string> take() {
    std::lock_guard lock(mu_);
    return std::exchange(notices_, {});
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::string> notices_;
};

}  // namespace

TEST_CASE("a committed change is told to the atlas's change feed and a rolled-back one never is",
          "[backends]") {
  auto atlas = ta::test::memoryAtlas();
  Heard heard;
  auto feed = ChangeFeed::start(*atlas, heard.listener());
  REQUIRE(feed.ok());

  REQUIRE(atlas->enqueueScan(ta::test::simScan(1, 8, 6, 0, 500), 1).ok());
  const std::string first = heard.waitFor("scans:");
  REQUIRE(!first.empty());
  heard.take();

  // A write of that scan's row, rolled back.
  {
    auto& impl = ta::storage::AtlasAccess::impl(*atlas);
    auto w = impl.writerLock();
    REQUIRE(w.ok());
    ta::storage::Transaction tx(*w->db, ta::storage::Transaction::kImmediate);
    REQUIRE(tx.begun().ok());
    auto st = w->db->prepare("UPDATE scans SET updated_at_ms = updated_at_ms + 1");
    REQUIRE(st.ok());
    REQUIRE((*st)->run().ok());
    CHECK((*st)->changes() == 1);
  }  // rolled back here

  // A second scan, committed: its notice comes, and none of the rolled-back
  // write before it (notices arrive in commit order).
  REQUIRE(atlas->enqueueScan(ta::test::simScan(2, 10, 6, 0, 500), 2).ok());
  const std::string second = heard.waitFor("scans:");
  REQUIRE(!second.empty());
  CHECK(second != first);
  for (const auto& n : heard.take()) CHECK(n != first);
  CHECK((*feed)->heard() >= 2);
}

TEST_CASE("a notice covers its own name, the rows of the table it names, and everything for *") {
  using ta::storage::noticeCovers;
  CHECK(noticeCovers("scans:12", "scans"));
  CHECK(noticeCovers("scans", "scans"));
  CHECK(noticeCovers("*", "scans"));
  CHECK_FALSE(noticeCovers("scan_points", "scans"));
  CHECK_FALSE(noticeCovers("scansx:1", "scans"));
  CHECK_FALSE(noticeCovers("submaps:3", "scans"));
  CHECK(ta::storage::submapNotice(ta::SubmapId{7}) == "submaps:7");
}

TEST_CASE(
    "a change feed on PostgreSQL whose connection is terminated connects again, tells that "
    "anything may have changed, and hears what is committed after",
    "[backends]") {
  if (!ta::test::onPostgres()) {
    SUCCEED("SQLite's notices are the writer's own, without a connection to lose");
    return;
  }
  const std::string url = ta::test::atlasWhere(":memory:");
  auto atlas = ta::storage::Atlas::open(url);
  REQUIRE(atlas.ok());
  Heard heard;
  ta::storage::ChangeFeedOptions options;
  options.first_backoff = 10ms;
  auto feed = ChangeFeed::start(**atlas, heard.listener(), options);
  REQUIRE(feed.ok());
  CHECK((*feed)->reconnects() == 0);

  auto admin = ta::storage::pg::Database::open(url, ta::storage::Database::Mode::kReadWrite);
  REQUIRE(admin.ok());
  auto killed = (*admin)->prepare(
      "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
      "WHERE datname = current_database() AND application_name = '" +
      std::string(ta::storage::kChangeFeedApplication) +
      "' "
      "AND pid <> pg_backend_pid()");
  REQUIRE(killed.ok());
  REQUIRE((*killed)->step().value());
  CHECK((*killed)->columnInt(0) == 1);
  (*killed)->reset();

  CHECK(heard.waitFor("*") == "*");
  CHECK((*feed)->reconnects() == 1);
  REQUIRE((*atlas)->enqueueScan(ta::test::simScan(3, 8, 6, 0, 500), 3).ok());
  CHECK(!heard.waitFor("scans:").empty());
}
