#pragma once
// MCAP files (the default storage of ROS 2 bags since Iron) read record by
// record from the start: the data section's Schema, Channel and Message
// records and those inside Chunks (uncompressed, "zstd" or "lz4", their
// CRC-32 checked when not zero); the summary and index records are skipped.
// A file cut short (a recorder that died) is an error naming the offset of
// the cut, not a silent end.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta::bag {

// A message as the storage holds it: its topic and ROS type (from the
// channel and its schema), the encoding ("cdr"), the recorder's log time
// (ns), and the serialized bytes (valid during the callback only).
struct BagMessage {
  std::string_view topic;
  std::string_view type;
  std::string_view encoding;
  std::int64_t log_time_ns = 0;
  std::string_view data;
  std::string where;  // "bag.mcap: byte 1234" or "bag.db3: row 17", for errors about it
};

// Which messages the reader hands over: true for a topic wanted.
using TopicFilter = std::function<bool(std::string_view topic)>;
// Returns an error to stop reading (which readMcap then returns).
using MessageVisitor = std::function<Status(const BagMessage&)>;

// Reads every message of `bytes` (a whole .mcap file named `file` in errors)
// on a topic `wanted` accepts, in file order. Errors (kCorrupt, or kInvalid
// for a structure the spec forbids) name the file and the byte offset of the
// record at fault ("run.mcap: byte 4096: chunk: CRC-32 ..."), for records inside a
// chunk the chunk's offset and the record's within its uncompressed records;
// kUnsupported for a compression other than "", "zstd" and "lz4".
Status readMcap(std::string_view bytes, const std::string& file, const TopicFilter& wanted,
                const MessageVisitor& visit);

// True when `bytes` starts with MCAP's magic (0x89 "MCAP0\r\n").
bool isMcap(std::string_view bytes);

// What one chunk's records may decompress to at most (1 GiB).
inline constexpr std::uint64_t kMaxMcapChunkBytes = std::uint64_t{1} << 30;

}  // namespace ta::bag
