#include "ta/storage/outbox.hpp"

#include <unistd.h>

#include <catch2/catch.hpp>
#include <string>

#include "fixtures.hpp"
#include "support/temp_dir.hpp"

using namespace ta;
using storage::Outbox;
using storage::OutboxState;

TEST_CASE(
    "the outbox queues a scan once, moves it through accepted and failed, and forgets it when "
    "told") {
  test::TempDir dir;
  const std::string path = (dir.path() / "outbox.sqlite").string();
  auto opened = Outbox::open(path);
  REQUIRE(opened.ok());
  Outbox& outbox = **opened;
  const ScanId a = test::idOf(1), b = test::idOf(2);
  CHECK(*outbox.enqueue(a, "/scans/a.ply", "{\"a\":1}", 100));
  CHECK(*outbox.enqueue(b, "/scans/b.ply", "{\"b\":1}", 100));
  // The same id again changes nothing, whatever it says.
  CHECK_FALSE(*outbox.enqueue(a, "/elsewhere.ply", "{}", 200));
  auto due = outbox.nextDue(OutboxState::kQueued, 100);
  REQUIRE(due.ok());
  REQUIRE(due->has_value());
  CHECK((*due)->scan_id == a);
  CHECK((*due)->points_path == "/scans/a.ply");
  CHECK((*due)->meta == "{\"a\":1}");

  // a backs off; b is due first, then nothing until a's time.
  REQUIRE(outbox.retryLater(a, 500, "link down", 100).ok());
  CHECK((*outbox.nextDue(OutboxState::kQueued, 100))->scan_id == b);
  REQUIRE(outbox.markAccepted(b, 110).ok());
  CHECK_FALSE(outbox.nextDue(OutboxState::kQueued, 499)->has_value());
  CHECK(*outbox.earliestTry() == std::optional<std::int64_t>(110));
  CHECK(*outbox.earliestTry(OutboxState::kQueued) == std::optional<std::int64_t>(500));
  CHECK((*outbox.nextDue(OutboxState::kAccepted, 110))->scan_id == b);
  // Still meshing on the server: asked again later, not a failed try.
  REQUIRE(outbox.deferTo(b, 115, "the server has it processing", 111).ok());
  CHECK_FALSE(outbox.nextDue(OutboxState::kAccepted, 114)->has_value());
  const auto waiting = outbox.nextDue(OutboxState::kAccepted, 115);
  REQUIRE(waiting->has_value());
  CHECK((*waiting)->attempts == 0);
  CHECK((*waiting)->last_error == "the server has it processing");

  REQUIRE(outbox.markFailed(a, "HTTP 409 conflict", 120).ok());
  REQUIRE(outbox.forget(b, 130).ok());
  // Forgotten once stored, it is not queued again.
  CHECK_FALSE(*outbox.enqueue(b, "/scans/b.ply", "{\"b\":1}", 140));
  const auto counts = outbox.counts();
  REQUIRE(counts.ok());
  CHECK(counts->queued == 0);
  CHECK(counts->accepted == 0);
  CHECK(counts->failed == 1);
  const auto entries = outbox.entries();
  REQUIRE(entries.ok());
  REQUIRE(entries->size() == 1);
  CHECK((*entries)[0].state == OutboxState::kFailed);
  CHECK((*entries)[0].attempts == 1);
  CHECK((*entries)[0].last_error == "HTTP 409 conflict");
  // Failed is not on its way: the outbox is drained.
  CHECK_FALSE(outbox.earliestTry()->has_value());
  CHECK(outbox.forget(b, 150).ok());
  CHECK(outbox.markAccepted(b, 1).error().code == ErrorCode::kNotFound);
}

TEST_CASE(
    "a second writer of an outbox is refused naming the holder, a reader is not, and the lock goes "
    "with the first") {
  test::TempDir dir;
  const std::string path = (dir.path() / "outbox.sqlite").string();
  {
    auto first = Outbox::open(path);
    REQUIRE(first.ok());
    REQUIRE((*first)->enqueue(test::idOf(1), "/a.ply", "{}", 1).ok());
    auto second = Outbox::open(path);
    REQUIRE_FALSE(second.ok());
    CHECK(second.error().code == ErrorCode::kBusy);
    CHECK_THAT(second.error().detail,
               Catch::Contains("atlas push pid " + std::to_string(getpid())));
    auto reader = Outbox::openForReading(path);
    REQUIRE(reader.ok());
    CHECK((*reader)->counts()->queued == 1);
  }
  auto later = Outbox::open(path);
  REQUIRE(later.ok());
  CHECK((*later)->counts()->queued == 1);  // durable
}

TEST_CASE("an outbox that is missing or not an outbox is refused, and nothing is changed") {
  test::TempDir dir;
  const std::string missing = (dir.path() / "none.sqlite").string();
  CHECK(Outbox::openForReading(missing).error().code == ErrorCode::kNotFound);
  // An atlas is a SQLite file too: not ours to write into.
  const std::string atlas_path = (dir.path() / "atlas.db").string();
  REQUIRE(storage::Atlas::open(atlas_path).ok());
  const auto as_outbox = Outbox::open(atlas_path);
  REQUIRE_FALSE(as_outbox.ok());
  CHECK(as_outbox.error().code == ErrorCode::kCorrupt);
  CHECK(Outbox::openForReading(atlas_path).error().code == ErrorCode::kCorrupt);
  REQUIRE(storage::Atlas::open(atlas_path).ok());
}
