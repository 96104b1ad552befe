#include "ta/bag/mcap.hpp"

#include <zlib.h>

#include <cstdio>
#include <map>
#include <string>

#include "decompress.hpp"

namespace ta::bag {
namespace {

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kDataEnd = 0x0f,
};

// Little-endian fields of one record's content, bounds-checked.
class Fields {
 public:
  Fields(std::string_view bytes, std::string where) : b_(bytes), where_(std::move(where)) {}

  template <typename T>
  Result<T> uint(const char* field) {
    if (b_.size() - pos_ < sizeof(T)) return cut(field);
    T v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i)
      v |= static_cast<T>(static_cast<unsigned char>(b_[pos_ + i])) << (8 * i);
    pos_ += sizeof(T);
    return v;
  }
  // uint32 length-prefixed bytes (String, and Schema's data).
  Result<std::string_view> bytes32(const char* field) {
    TA_ASSIGN_OR_RETURN(const std::uint32_t n, uint<std::uint32_t>(field));
    return take(field, n);
  }
  Result<std::string_view> bytes64(const char* field) {
    TA_ASSIGN_OR_RETURN(const std::uint64_t n, uint<std::uint64_t>(field));
    return take(field, n);
  }
  std::string_view rest() {
    const auto r = b_.substr(pos_);
    pos_ = b_.size();
    return r;
  }

 private:
  Result<std::string_view> take(const char* field, std::uint64_t n) {
    if (n > b_.size() - pos_) {
      return Error::corrupt(where_, std::string(field) + ": " + std::to_string(n) +
                                        " bytes said, " + std::to_string(b_.size() - pos_) +
                                        " left in the record");
    }
    const auto v = b_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  Error cut(const char* field) const {
    return Error::corrupt(where_, std::string(field) + ": the record ends first");
  }

  std::string_view b_;
  std::size_t pos_ = 0;
  std::string where_;
};

struct Channel {
  std::string topic, encoding;
  std::uint16_t schema_id = 0;
};

class McapReader {
 public:
  McapReader(const std::string& file, const TopicFilter& wanted, const MessageVisitor& visit)
      : file_(file), wanted_(wanted), visit_(visit) {}

  Status readFile(std::string_view bytes) {
    if (!isMcap(bytes)) return Error::invalid(file_ + ": byte 0", "not MCAP (no magic)");
    std::size_t pos = kMagic.size();
    bool first = true;
    for (;;) {
      if (pos == bytes.size())
        return Error::corrupt(at(pos), "the file ends before its footer (cut short?)");
      std::uint8_t op = 0;
      std::string_view content;
      TA_RETURN_IF_ERROR(record(bytes, pos, op, content, at(pos)));
      const std::string where = at(pos);
      if (first && op != kHeader) return Error::corrupt(where, "the first record is not a header");
      first = false;
      if (op == kFooter) {
        const std::size_t end = pos + 9 + content.size();
        if (bytes.substr(end) != kMagic)
          return Error::corrupt(at(end), "no closing magic after the footer");
        return {};
      }
      if (op == kChunk) {
        TA_RETURN_IF_ERROR(chunk(content, where));
      } else {
        TA_RETURN_IF_ERROR(dataRecord(op, content, where));
      }
      pos += 9 + content.size();
    }
  }

 private:
  std::string at(std::size_t offset) const { return file_ + ": byte " + std::to_string(offset); }

  // The record at `pos` of `bytes`: opcode, uint64 length, content.
  static Status record(std::string_view bytes, std::size_t pos, std::uint8_t& op,
                       std::string_view& content, const std::string& where) {
    if (bytes.size() - pos < 9)
      return Error::corrupt(
          where, "a record header of 9 bytes, " + std::to_string(bytes.size() - pos) + " left");
    op = static_cast<std::uint8_t>(bytes[pos]);
    std::uint64_t n = 0;
    for (int i = 0; i < 8; ++i)
      n |= std::uint64_t{static_cast<unsigned char>(bytes[pos + 1 + i])} << (8 * i);
    if (n > bytes.size() - pos - 9) {
      return Error::corrupt(where, "record (opcode 0x" + hex(op) + ") of " + std::to_string(n) +
                                       " bytes, " + std::to_string(bytes.size() - pos - 9) +
                                       " left (cut short?)");
    }
    content = bytes.substr(pos + 9, n);
    return {};
  }

  static std::string hex(std::uint8_t v) {
    const char* d = "0123456789abcdef";
    return {d[v >> 4], d[v & 15]};
  }

  Status chunk(std::string_view content, const std::string& where) {
    Fields f(content, where + ": chunk");
    TA_ASSIGN_OR_RETURN(const std::uint64_t start, f.uint<std::uint64_t>("message_start_time"));
    TA_ASSIGN_OR_RETURN(const std::uint64_t end, f.uint<std::uint64_t>("message_end_time"));
    (void)start;
    (void)end;
    TA_ASSIGN_OR_RETURN(const std::uint64_t size, f.uint<std::uint64_t>("uncompressed_size"));
    TA_ASSIGN_OR_RETURN(const std::uint32_t crc, f.uint<std::uint32_t>("uncompressed_crc"));
    TA_ASSIGN_OR_RETURN(const std::string_view compression, f.bytes32("compression"));
    TA_ASSIGN_OR_RETURN(const std::string_view records, f.bytes64("records"));
    if (size > kMaxMcapChunkBytes) {
      return Error::unsupported(where + ": chunk", "uncompressed_size " + std::to_string(size) +
                                                       " is over the 1 GiB we read");
    }
    std::string inflated;
    std::string_view plain;
    if (compression.empty()) {
      if (records.size() != size) {
        return Error::corrupt(where + ": chunk", "uncompressed_size " + std::to_string(size) +
                                                     ", records of " +
                                                     std::to_string(records.size()) + " bytes");
      }
      plain = records;
    } else if (compression == "zstd") {
      TA_ASSIGN_OR_RETURN(inflated, zstdDecompress(records, size, where + ": chunk", true));
      plain = inflated;
    } else if (compression == "lz4") {
      TA_ASSIGN_OR_RETURN(inflated, lz4Decompress(records, size, where + ": chunk"));
      plain = inflated;
    } else {
      return Error::unsupported(where + ": chunk", "compression '" + std::string(compression) +
                                                       "' (\"\", zstd and lz4 are read)");
    }
    if (crc != 0) {
      const auto got = static_cast<std::uint32_t>(
          crc32(0, reinterpret_cast<const Bytef*>(plain.data()), static_cast<uInt>(plain.size())));
      if (got != crc) {
        return Error::corrupt(where + ": chunk", "CRC-32 of the records is " + hex32(got) +
                                                     ", the chunk says " + hex32(crc));
      }
    }
    std::size_t pos = 0;
    while (pos < plain.size()) {
      const std::string inner = where + ": chunk: record at byte " + std::to_string(pos);
      std::uint8_t op = 0;
      std::string_view rec;
      TA_RETURN_IF_ERROR(record(plain, pos, op, rec, inner));
      if (op == kChunk || op == kHeader || op == kFooter || op == kDataEnd)
        return Error::corrupt(inner, "opcode 0x" + hex(op) + " may not be inside a chunk");
      TA_RETURN_IF_ERROR(dataRecord(op, rec, inner));
      pos += 9 + rec.size();
    }
    return {};
  }

  static std::string hex32(std::uint32_t v) {
    char buf[12];
    std::snprintf(buf, sizeof buf, "%08x", v);
    return buf;
  }

  Status dataRecord(std::uint8_t op, std::string_view content, const std::string& where) {
    if (op == kSchema) {
      Fields f(content, where + ": schema");
      TA_ASSIGN_OR_RETURN(const std::uint16_t id, f.uint<std::uint16_t>("id"));
      TA_ASSIGN_OR_RETURN(const std::string_view name, f.bytes32("name"));
      TA_ASSIGN_OR_RETURN(const std::string_view encoding, f.bytes32("encoding"));
      TA_ASSIGN_OR_RETURN(const std::string_view data, f.bytes32("data"));
      (void)encoding;
      (void)data;
      if (id != 0) schemas_[id] = std::string(name);  // id 0 is invalid: ignored (spec)
    } else if (op == kChannel) {
      Fields f(content, where + ": channel");
      TA_ASSIGN_OR_RETURN(const std::uint16_t id, f.uint<std::uint16_t>("id"));
      Channel c;
      TA_ASSIGN_OR_RETURN(c.schema_id, f.uint<std::uint16_t>("schema_id"));
      TA_ASSIGN_OR_RETURN(const std::string_view topic, f.bytes32("topic"));
      TA_ASSIGN_OR_RETURN(const std::string_view encoding, f.bytes32("message_encoding"));
      c.topic = topic;
      c.encoding = encoding;
      channels_[id] = std::move(c);
    } else if (op == kMessage) {
      Fields f(content, where + ": message");
      TA_ASSIGN_OR_RETURN(const std::uint16_t channel_id, f.uint<std::uint16_t>("channel_id"));
      TA_ASSIGN_OR_RETURN(const std::uint32_t sequence, f.uint<std::uint32_t>("sequence"));
      (void)sequence;
      TA_ASSIGN_OR_RETURN(const std::uint64_t log_time, f.uint<std::uint64_t>("log_time"));
      TA_ASSIGN_OR_RETURN(const std::uint64_t publish_time, f.uint<std::uint64_t>("publish_time"));
      (void)publish_time;
      const auto c = channels_.find(channel_id);
      if (c == channels_.end()) {
        return Error::corrupt(where + ": message",
                              "channel " + std::to_string(channel_id) + " not defined before it");
      }
      if (!wanted_(c->second.topic)) return {};
      BagMessage m;
      m.topic = c->second.topic;
      const auto s = schemas_.find(c->second.schema_id);
      m.type = s == schemas_.end() ? std::string_view() : std::string_view(s->second);
      m.encoding = c->second.encoding;
      m.log_time_ns = static_cast<std::int64_t>(log_time);
      m.data = f.rest();
      m.where = where;
      return visit_(m);
    }
    // Every other record (attachments, metadata, indexes, statistics) is skipped.
    return {};
  }

  const std::string& file_;
  const TopicFilter& wanted_;
  const MessageVisitor& visit_;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, Channel> channels_;
};

}  // namespace

bool isMcap(std::string_view bytes) {
  return bytes.substr(0, kMagic.size()) == kMagic;
}

Status readMcap(std::string_view bytes, const std::string& file, const TopicFilter& wanted,
                const MessageVisitor& visit) {
  McapReader reader(file, wanted, visit);
  return reader.readFile(bytes);
}

}  // namespace ta::bag
