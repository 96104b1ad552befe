#pragma once
// ROS 2 bags for the tests, written by writers we did not write: the CDR of
// each message by @foxglove/cdr and MCAP files by @mcap/core, through
// tests/js/write_bag.mjs (node: TA_NODE_PATH, TA_JS_DIR); rosbag2's sqlite3
// .db3 (its topics and messages tables) filled here with those CDR bytes,
// optionally zstd-compressed per message as rosbag2's compression_mode
// message stores them.

#include <sqlite3.h>
#include <zstd.h>

#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ta/core/pose.hpp"
#include "tools/run_program.hpp"

namespace ta::test {

// How a PointCloud2's points are laid out: x, y, z as FLOAT32 (7) or
// FLOAT64 (8) at offsets inside point_step, rows of `width` points with
// row_padding bytes after each, an optional uint16 intensity, either byte
// order of the data and of the CDR.
struct CloudLayout {
  int xyz_type = 7;
  std::uint32_t x_offset = 0, y_offset = 4, z_offset = 8;
  std::uint32_t point_step = 12;
  std::uint32_t height = 1;  // width = points / height
  std::uint32_t row_padding = 0;
  bool intensity = false;  // uint16 at intensity_offset
  std::uint32_t intensity_offset = 12;
  bool is_bigendian = false;
  bool big_endian_cdr = false;
  bool is_dense = true;
  // A packed colour field ("rgb" or "rgba", FLOAT32 = 7 or UINT32 = 6) at
  // rgb_offset when named: write_bag.mjs writes bagPackedRgb's bytes.
  std::string rgb_name;
  std::uint8_t rgb_type = 6;
  std::uint32_t rgb_offset = 12;
};

// The packed 0x(AA)RRGGBB colour write_bag.mjs gives point i (alpha 0xff
// for an rgba field).
inline std::uint32_t bagPackedRgb(std::size_t i, bool alpha) {
  return (alpha ? 0xff000000u : 0u) | static_cast<std::uint32_t>((i * 37) % 256) << 16 |
         static_cast<std::uint32_t>((i * 91) % 256) << 8 |
         static_cast<std::uint32_t>((i * 13) % 256);
}

inline void writeBytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

inline std::string readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A message of the plan: a PointCloud2 of `points` (their float32 bytes in
// `points_file`, written here).
inline nlohmann::json cloudMessage(const std::string& topic, std::int64_t stamp_ns,
                                   const std::string& frame_id,
                                   const std::vector<Eigen::Vector3f>& points, const CloudLayout& l,
                                   const std::filesystem::path& points_file) {
  std::string raw(points.size() * 12, '\0');
  for (std::size_t i = 0; i < points.size(); ++i)
    std::memcpy(raw.data() + 12 * i, points[i].data(), 12);
  writeBytes(points_file, raw);
  const std::uint32_t width = static_cast<std::uint32_t>(points.size() / l.height);
  REQUIRE(std::size_t{width} * l.height == points.size());
  nlohmann::json fields =
      nlohmann::json::array({{{"name", "x"}, {"offset", l.x_offset}, {"datatype", l.xyz_type}},
                             {{"name", "y"}, {"offset", l.y_offset}, {"datatype", l.xyz_type}},
                             {{"name", "z"}, {"offset", l.z_offset}, {"datatype", l.xyz_type}}});
  if (l.intensity)
    fields.push_back({{"name", "intensity"}, {"offset", l.intensity_offset}, {"datatype", 4}});
  if (!l.rgb_name.empty())
    fields.push_back({{"name", l.rgb_name}, {"offset", l.rgb_offset}, {"datatype", l.rgb_type}});
  return {{"topic", topic},
          {"type", "sensor_msgs/msg/PointCloud2"},
          {"log_time_ns", std::to_string(stamp_ns)},
          {"msg",
           {{"stamp_ns", std::to_string(stamp_ns)},
            {"frame_id", frame_id},
            {"points_file", points_file.string()},
            {"height", l.height},
            {"width", width},
            {"point_step", l.point_step},
            {"row_step", width * l.point_step + l.row_padding},
            {"fields", fields},
            {"is_bigendian", l.is_bigendian},
            {"big_endian_cdr", l.big_endian_cdr},
            {"is_dense", l.is_dense}}}};
}

inline nlohmann::json poseJson(const Pose& p) {
  return {{"t", {p.translation_m.x(), p.translation_m.y(), p.translation_m.z()}},
          {"q", {p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()}}};
}

// A pose message of `type` (PoseStamped, PoseWithCovarianceStamped, Odometry).
inline nlohmann::json poseMessage(
    const std::string& topic, const std::string& type, std::int64_t stamp_ns, const Pose& pose,
    const std::vector<double>& covariance = std::vector<double>(36, 0.0)) {
  return {{"topic", topic},
          {"type", type},
          {"log_time_ns", std::to_string(stamp_ns)},
          {"msg",
           {{"stamp_ns", std::to_string(stamp_ns)},
            {"frame_id", "map"},
            {"child_frame_id", "lidar"},
            {"pose", poseJson(pose)},
            {"covariance", covariance}}}};
}

// A tf2_msgs/TFMessage on `topic` (/tf or /tf_static) of one transform parent -> child.
inline nlohmann::json tfMessage(const std::string& topic, std::int64_t stamp_ns,
                                const std::string& parent, const std::string& child,
                                const Pose& T_parent_child) {
  return {{"topic", topic},
          {"type", "tf2_msgs/msg/TFMessage"},
          {"log_time_ns", std::to_string(stamp_ns)},
          {"msg",
           {{"transforms",
             {{{"stamp_ns", std::to_string(stamp_ns)},
               {"frame_id", parent},
               {"child_frame_id", child},
               {"pose", poseJson(T_parent_child)}}}}}}};
}

// Runs write_bag.mjs on `messages`: an MCAP at `mcap` (if not empty) with
// chunks compressed by `compression` ("", "zstd", "lz4"), and each
// message's CDR as cdr_dir/<i>.cdr (if not empty).
inline void writeBagWithNode(const std::filesystem::path& plan_path, const nlohmann::json& messages,
                             const std::filesystem::path& mcap, const std::string& compression,
                             const std::filesystem::path& cdr_dir = {},
                             std::size_t chunk_size = 64 * 1024) {
  INFO("@mcap/core and @foxglove/cdr are installed by `make deps` (npm ci in " << TA_JS_DIR << ")");
  REQUIRE(std::filesystem::exists(std::filesystem::path(TA_JS_DIR) / "node_modules" / "@mcap" /
                                  "core"));
  nlohmann::json plan = {
      {"mcap", mcap.empty() ? nlohmann::json() : nlohmann::json(mcap.string())},
      {"cdr_dir", cdr_dir.empty() ? nlohmann::json() : nlohmann::json(cdr_dir.string())},
      {"compression", compression},
      {"chunk_size", chunk_size},
      {"messages", messages}};
  writeBytes(plan_path, plan.dump());
  const auto run =
      runProgram(TA_NODE_PATH, {std::string(TA_JS_DIR) + "/write_bag.mjs", plan_path.string()});
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
}

// A rosbag2 sqlite3 .db3 of `messages` (the plan's) whose CDR bytes are in
// cdr_dir/<i>.cdr; zstd_messages stores each compressed (compression_mode message).
inline void writeDb3(const std::filesystem::path& db3, const nlohmann::json& messages,
                     const std::filesystem::path& cdr_dir, bool zstd_messages) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(db3.string().c_str(), &db) == SQLITE_OK);
  auto exec = [&](const std::string& sql) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
    INFO(sql << ": " << (err ? err : ""));
    sqlite3_free(err);
    REQUIRE(rc == SQLITE_OK);
  };
  // rosbag2's schema (sqlite_storage.cpp, schema version 3).
  exec(
      "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
      "INSERT INTO schema VALUES (3, 'humble');"
      "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
      "metadata TEXT NOT NULL);"
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
      "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
      "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
      "CREATE INDEX timestamp_idx ON messages (timestamp ASC);");
  std::map<std::string, int> topic_ids;
  sqlite3_stmt* ins = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)",
                             -1, &ins, nullptr) == SQLITE_OK);
  for (std::size_t i = 0; i < messages.size(); ++i) {
    const auto& m = messages[i];
    const std::string topic = m.at("topic");
    if (!topic_ids.count(topic)) {
      const int id = static_cast<int>(topic_ids.size()) + 1;
      topic_ids[topic] = id;
      exec("INSERT INTO topics VALUES (" + std::to_string(id) + ", '" + topic + "', '" +
           m.at("type").get<std::string>() + "', 'cdr', '')");
    }
    std::string data = readBytes(cdr_dir / (std::to_string(i) + ".cdr"));
    if (zstd_messages) {
      std::string z(ZSTD_compressBound(data.size()), '\0');
      const std::size_t n = ZSTD_compress(z.data(), z.size(), data.data(), data.size(), 3);
      REQUIRE_FALSE(ZSTD_isError(n));
      z.resize(n);
      data = z;
    }
    sqlite3_bind_int(ins, 1, topic_ids[topic]);
    sqlite3_bind_int64(ins, 2, std::stoll(m.at("log_time_ns").get<std::string>()));
    sqlite3_bind_blob(ins, 3, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    REQUIRE(sqlite3_step(ins) == SQLITE_DONE);
    sqlite3_reset(ins);
  }
  sqlite3_finalize(ins);
  sqlite3_close(db);
}

// rosbag2's metadata.yaml for a bag of `files` in `storage` ("mcap", "sqlite3").
inline std::string bagMetadataYaml(const std::string& storage,
                                   const std::vector<std::string>& files,
                                   const std::string& compression_mode = "") {
  std::string y = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: " + storage +
                  "\n  relative_file_paths:\n";
  for (const auto& f : files) y += "    - " + f + "\n";
  y += "  compression_format: " + std::string(compression_mode.empty() ? "\"\"" : "zstd") +
       "\n  compression_mode: " + (compression_mode.empty() ? "\"\"" : compression_mode) + "\n";
  return y;
}

}  // namespace ta::test
