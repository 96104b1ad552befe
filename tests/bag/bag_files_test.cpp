// Bag storage read back from outside writers: MCAP by @mcap/core (chunks
// uncompressed, zstd, lz4), rosbag2's sqlite3 .db3 (plain and with
// zstd-compressed messages) with @foxglove/cdr's messages; and the errors
// of damaged files, naming the file and the byte offset or row.

#include "ta/bag/bag_files.hpp"

#include <catch2/catch.hpp>

#include "support/bag_writer.hpp"
#include "support/temp_dir.hpp"
#include "ta/bag/mcap.hpp"
#include "ta/bag/messages.hpp"

namespace {

struct Read {
  std::vector<std::string> topics, data;
  std::vector<std::int64_t> times;
};

nlohmann::json someMessages(const ta::test::TempDir& dir, int clouds) {
  nlohmann::json m = nlohmann::json::array();
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 300; ++i) points.emplace_back(0.01f * i, 1.0f, -0.5f * i);
  for (int i = 0; i < clouds; ++i) {
    const std::int64_t t = 1000000000ll * (100 + i);
    m.push_back(ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseStamped", t, ta::Pose{}));
    m.push_back(ta::test::cloudMessage("/points", t + 1, "lidar", points, {},
                                       dir.path() / ("p" + std::to_string(i) + ".bin")));
  }
  return m;
}

ta::Status readAll(const std::filesystem::path& path, Read& out, const char* topic = nullptr) {
  auto layout = ta::bag::findBagFiles(path);
  if (!layout.ok()) return layout.error();
  return ta::bag::readBag(
      *layout, [&](std::string_view t) { return !topic || t == topic; },
      [&](const ta::bag::BagMessage& m) -> ta::Status {
        out.topics.emplace_back(m.topic);
        out.data.emplace_back(m.data);
        out.times.push_back(m.log_time_ns);
        return {};
      });
}

}  // namespace

TEST_CASE("MCAP files of @mcap/core read message for message, chunks uncompressed, zstd or lz4") {
  ta::test::TempDir dir;
  const auto messages = someMessages(dir, 4);
  for (const char* compression : {"", "zstd", "lz4"}) {
    CAPTURE(compression);
    const auto mcap = dir.path() / (std::string("bag_") + compression + ".mcap");
    // Chunks smaller than a cloud: one message or two each.
    ta::test::writeBagWithNode(dir.path() / "plan.json", messages, mcap, compression, dir.path(),
                               2000);
    Read all;
    const auto st = readAll(mcap, all);
    INFO((st.ok() ? "" : st.error().message()));
    REQUIRE(st.ok());
    REQUIRE(all.data.size() == messages.size());
    for (std::size_t i = 0; i < messages.size(); ++i) {
      CHECK(all.topics[i] == messages[i].at("topic").get<std::string>());
      CHECK(all.times[i] == std::stoll(messages[i].at("log_time_ns").get<std::string>()));
      CHECK(all.data[i] == ta::test::readBytes(dir.path() / (std::to_string(i) + ".cdr")));
    }
    Read clouds;
    REQUIRE(readAll(mcap, clouds, "/points").ok());
    CHECK(clouds.data.size() == 4);
  }
}

TEST_CASE("rosbag2 .db3 bags read by timestamp, plain or with zstd-compressed messages") {
  ta::test::TempDir dir;
  const auto messages = someMessages(dir, 3);
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, {}, "", dir.path());
  for (const bool zstd : {false, true}) {
    CAPTURE(zstd);
    const auto bag = dir.path() / (zstd ? "zbag" : "bag");
    std::filesystem::create_directories(bag);
    ta::test::writeDb3(bag / "bag_0.db3", messages, dir.path(), zstd);
    ta::test::writeBytes(bag / "metadata.yaml", ta::test::bagMetadataYaml("sqlite3", {"bag_0.db3"},
                                                                          zstd ? "message" : ""));
    Read all;
    const auto st = readAll(bag, all);
    INFO((st.ok() ? "" : st.error().message()));
    REQUIRE(st.ok());
    REQUIRE(all.data.size() == messages.size());
    for (std::size_t i = 0; i < messages.size(); ++i)
      CHECK(all.data[i] == ta::test::readBytes(dir.path() / (std::to_string(i) + ".cdr")));
    const auto layout = ta::bag::findBagFiles(bag);
    REQUIRE(layout.ok());
    CHECK(layout->name == (zstd ? "zbag" : "bag"));
  }
}

TEST_CASE("a damaged MCAP file is refused naming the file and the byte offset of the fault") {
  ta::test::TempDir dir;
  const auto messages = someMessages(dir, 2);
  const auto plain = dir.path() / "plain.mcap";
  const auto lz4 = dir.path() / "lz4.mcap";
  const auto zstd = dir.path() / "zstd.mcap";
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, plain, "");
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, lz4, "lz4");
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, zstd, "zstd");
  auto read = [&](const std::string& bytes) {
    return ta::bag::readMcap(
        bytes, "x.mcap", [](std::string_view) { return true; },
        [](const ta::bag::BagMessage& m) -> ta::Status {
          // Every message handed over decodes or is refused by name.
          if (m.topic == "/points") {
            const auto c = ta::bag::decodePointCloud2(m.data);
            if (!c.ok()) return c.error();
          }
          return {};
        });
  };
  for (const auto& path : {plain, lz4, zstd}) {
    CAPTURE(path.filename().string());
    const std::string bytes = ta::test::readBytes(path);
    REQUIRE(read(bytes).ok());
    // Cut anywhere: an error at a byte offset, never a crash.
    for (std::size_t n = 0; n < bytes.size(); n += 1 + n / 50) {
      CAPTURE(n);
      const auto cut = read(bytes.substr(0, n));
      REQUIRE_FALSE(cut.ok());
      CHECK_THAT(cut.error().where, Catch::StartsWith("x.mcap: byte "));
    }
    // A byte flipped anywhere past the magic: an error or (in a field no one
    // checks, such as a timestamp) a read that still stops cleanly.
    for (std::size_t at = 8; at < bytes.size(); at += 7) {
      std::string flipped = bytes;
      flipped[at] = static_cast<char>(flipped[at] ^ 0x5a);
      const auto st = read(flipped);
      if (!st.ok()) CHECK_FALSE(st.error().where.empty());
    }
  }
  // The plain file's first message's cloud: flip a point's byte, the chunk's CRC-32 tells.
  std::string bytes = ta::test::readBytes(plain);
  const auto at = bytes.find("lidar");
  REQUIRE(at != std::string::npos);
  bytes[at + 200] = static_cast<char>(bytes[at + 200] ^ 1);
  const auto crc = read(bytes);
  REQUIRE_FALSE(crc.ok());
  CHECK(crc.error().code == ta::ErrorCode::kCorrupt);
  CHECK_THAT(crc.error().message(), Catch::Contains("chunk") && Catch::Contains("CRC-32"));
  CHECK_THAT(crc.error().where, Catch::StartsWith("x.mcap: byte "));
  CHECK(read("\x89MCAP0\r").error().where == "x.mcap: byte 0");
}

TEST_CASE(
    "a .db3 that is not a rosbag2 database, or a message that is bad zstd, names the file and "
    "row") {
  ta::test::TempDir dir;
  const auto messages = someMessages(dir, 2);
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, {}, "", dir.path());
  const auto db3 = dir.path() / "bag.db3";
  ta::test::writeDb3(db3, messages, dir.path(), true);
  std::string bytes = ta::test::readBytes(db3);
  auto read = [&](std::string b) {
    return ta::bag::readDb3(
        std::move(b), "bag.db3", [](std::string_view) { return true; },
        [](const ta::bag::BagMessage&) -> ta::Status { return {}; });
  };
  REQUIRE(read(bytes).ok());
  // The third message's zstd frame cut short.
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(db3.string().c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_exec(db, "UPDATE messages SET data = substr(data, 1, 20) WHERE id = 3", nullptr,
                       nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(db);
  const auto row = read(ta::test::readBytes(db3));
  REQUIRE_FALSE(row.ok());
  CHECK_THAT(row.error().where, Catch::StartsWith("bag.db3: row 3"));
  CHECK_THAT(row.error().detail, Catch::Contains("zstd"));
  const auto not_sqlite = read(std::string(200, 'x'));
  REQUIRE_FALSE(not_sqlite.ok());
  CHECK(not_sqlite.error().where == "bag.db3");
  // A header and no tables: not rosbag2's.
  std::string empty = bytes.substr(0, 100);
  const auto no_tables = read(empty);
  REQUIRE_FALSE(no_tables.ok());
  CHECK(no_tables.error().where == "bag.db3");
}

TEST_CASE("bag files compressed whole (compression_mode file) read as their plain twins") {
  ta::test::TempDir dir;
  const auto messages = someMessages(dir, 2);
  const auto bag = dir.path() / "filebag";
  std::filesystem::create_directories(bag);
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, dir.path() / "plain.mcap", "",
                             dir.path());
  ta::test::writeDb3(dir.path() / "plain.db3", messages, dir.path(), false);
  auto compress = [](const std::string& in) {
    std::string z(ZSTD_compressBound(in.size()), '\0');
    const std::size_t n = ZSTD_compress(z.data(), z.size(), in.data(), in.size(), 3);
    REQUIRE_FALSE(ZSTD_isError(n));
    z.resize(n);
    return z;
  };
  ta::test::writeBytes(bag / "filebag_0.mcap.zstd",
                       compress(ta::test::readBytes(dir.path() / "plain.mcap")));
  ta::test::writeBytes(bag / "filebag_1.db3.zstd",
                       compress(ta::test::readBytes(dir.path() / "plain.db3")));
  ta::test::writeBytes(
      bag / "metadata.yaml",
      ta::test::bagMetadataYaml("mcap", {"filebag_0.mcap.zstd", "filebag_1.db3.zstd"}, "file"));
  Read all;
  const auto st = readAll(bag, all);
  INFO((st.ok() ? "" : st.error().message()));
  REQUIRE(st.ok());
  REQUIRE(all.data.size() == 2 * messages.size());
  for (std::size_t i = 0; i < all.data.size(); ++i)
    CHECK(all.data[i] ==
          ta::test::readBytes(dir.path() / (std::to_string(i % messages.size()) + ".cdr")));
}
