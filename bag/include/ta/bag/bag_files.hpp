#pragma once
// A ROS 2 bag on disk: a folder with rosbag2's metadata.yaml and its storage
// files (.mcap or sqlite3 .db3, each possibly compressed whole as .zstd when
// recorded with compression_mode file), or a bare .mcap or .db3 file. Files
// are told apart by their first bytes, not their names.

#include <filesystem>
#include <string>
#include <vector>

#include "ta/bag/mcap.hpp"
#include "ta/core/result.hpp"

namespace ta::bag {

enum class StorageFormat { kMcap, kSqlite3 };

struct BagFile {
  std::filesystem::path path;
  StorageFormat format = StorageFormat::kMcap;
  bool zstd_file = false;  // compressed whole (compression_mode: file)
};

struct BagLayout {
  std::string name;  // the folder's name, or a bare file's stem: part of the scan ids
  std::vector<BagFile> files;
};

// The storage files of the bag at `path`, in recording order: those that
// metadata.yaml's relative_file_paths lists, or without it every .mcap,
// .db3 (and their .zstd) in the folder by name. Errors: kNotFound for a
// path with no bag; kInvalid naming the file whose bytes are neither MCAP,
// SQLite nor zstd.
Result<BagLayout> findBagFiles(const std::filesystem::path& path);

// True when `path` looks like a bag: a folder holding metadata.yaml, or a
// file whose name ends in .mcap, .db3 (or those + .zstd), or whose first bytes are MCAP's.
bool looksLikeBag(const std::filesystem::path& path);

// Every message on a topic `wanted` accepts, file after file of the bag (MCAP
// in file order; .db3 by timestamp, then row). Errors name the file and the
// byte offset (MCAP) or row (.db3); see readMcap and readDb3.
Status readBag(const BagLayout& bag, const TopicFilter& wanted, const MessageVisitor& visit);

// A rosbag2 sqlite3 database (its bytes, as read from the file named `file`):
// its topics table (id, name, type, serialization_format) and messages table
// (id, topic_id, timestamp, data), the messages of wanted topics by
// timestamp; a message stored zstd-compressed (compression_mode message) is
// decompressed. Errors: kInvalid naming the file for bytes SQLite cannot
// open or tables that are missing, kCorrupt naming "row N" for a message at
// fault.
Status readDb3(std::string bytes, const std::string& file, const TopicFilter& wanted,
               const MessageVisitor& visit);

// The largest storage file or message we decompress (4 GiB).
inline constexpr std::size_t kMaxBagFileBytes = std::size_t{1} << 32;

}  // namespace ta::bag
