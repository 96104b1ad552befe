#include "ta/bag/bag_files.hpp"

#include <algorithm>
#include <fstream>
#include <system_error>

#include "decompress.hpp"

namespace ta::bag {
namespace {

bool endsWith(const std::string& s, std::string_view tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool storageName(const std::string& name) {
  for (const char* ext : {".mcap", ".db3", ".mcap.zstd", ".db3.zstd"}) {
    if (endsWith(name, ext)) return true;
  }
  return false;
}

Result<std::string> readBytes(const std::filesystem::path& path, std::size_t max_bytes) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Error::notFound(path.string(), ec.message());
  if (size > max_bytes)
    return Error::unsupported(path.string(), "larger than the 4 GiB a bag file may be");
  std::ifstream in(path, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(size)))
    return Error::io(path.string(), "could not read");
  return bytes;
}

Result<std::string> readHead(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error::notFound(path.string(), "cannot open");
  std::string head(16, '\0');
  in.read(head.data(), 16);
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head;
}

Result<BagFile> classify(const std::filesystem::path& path) {
  TA_ASSIGN_OR_RETURN(const std::string head, readHead(path));
  BagFile f;
  f.path = path;
  if (isMcap(head)) {
    f.format = StorageFormat::kMcap;
  } else if (head.compare(0, 16, std::string("SQLite format 3\0", 16)) == 0) {
    f.format = StorageFormat::kSqlite3;
  } else if (isZstd(head) &&
             (endsWith(path.string(), ".mcap.zstd") || endsWith(path.string(), ".db3.zstd"))) {
    f.zstd_file = true;
    f.format =
        endsWith(path.string(), ".mcap.zstd") ? StorageFormat::kMcap : StorageFormat::kSqlite3;
  } else {
    return Error::invalid(path.string(), "neither MCAP, SQLite nor zstd-compressed storage");
  }
  return f;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\"'");
  const auto e = s.find_last_not_of(" \t\r\"'");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

// relative_file_paths of rosbag2's metadata.yaml: a block list under that
// key (rosbag2 writes no flow style for it). Nothing else is needed.
std::vector<std::string> relativeFilePaths(const std::string& yaml) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  int key_indent = -1;
  while (pos < yaml.size()) {
    std::size_t end = yaml.find('\n', pos);
    if (end == std::string::npos) end = yaml.size();
    const std::string line = yaml.substr(pos, end - pos);
    pos = end + 1;
    const auto first = line.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    const int indent = static_cast<int>(first);
    if (key_indent < 0) {
      if (line.compare(first, 20, "relative_file_paths:") == 0) key_indent = indent;
      continue;
    }
    if (line[first] == '-' && indent >= key_indent) {
      out.push_back(trim(line.substr(first + 1)));
    } else {
      break;
    }
  }
  return out;
}

}  // namespace

bool looksLikeBag(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return std::filesystem::is_regular_file(path / "metadata.yaml", ec);
  if (storageName(path.filename().string())) return true;
  const auto head = readHead(path);
  return head.ok() && isMcap(*head);
}

Result<BagLayout> findBagFiles(const std::filesystem::path& path) {
  std::error_code ec;
  BagLayout bag;
  if (!std::filesystem::is_directory(path, ec)) {
    if (!std::filesystem::is_regular_file(path, ec))
      return Error::notFound(path.string(), "no such bag (folder or .mcap/.db3 file)");
    TA_ASSIGN_OR_RETURN(BagFile f, classify(path));
    std::string stem = path.filename().string();
    for (const char* ext : {".zstd", ".mcap", ".db3"}) {
      if (endsWith(stem, ext)) stem.resize(stem.size() - std::string_view(ext).size());
    }
    bag.name = stem;
    bag.files.push_back(std::move(f));
    return bag;
  }
  bag.name = std::filesystem::absolute(path, ec).lexically_normal().filename().string();
  if (bag.name.empty())
    bag.name = std::filesystem::absolute(path, ec).parent_path().filename().string();
  std::vector<std::filesystem::path> names;
  if (std::filesystem::is_regular_file(path / "metadata.yaml", ec)) {
    TA_ASSIGN_OR_RETURN(const std::string yaml, readBytes(path / "metadata.yaml", 1 << 24));
    for (const auto& rel : relativeFilePaths(yaml)) names.push_back(path / rel);
  }
  if (names.empty()) {
    for (const auto& entry : std::filesystem::directory_iterator(path, ec)) {
      if (entry.is_regular_file() && storageName(entry.path().filename().string()))
        names.push_back(entry.path());
    }
    std::sort(names.begin(), names.end());
  }
  if (names.empty())
    return Error::notFound(path.string(), "a folder with no bag storage (.mcap or .db3) in it");
  for (const auto& name : names) {
    TA_ASSIGN_OR_RETURN(BagFile f, classify(name));
    bag.files.push_back(std::move(f));
  }
  return bag;
}

Status readBag(const BagLayout& bag, const TopicFilter& wanted, const MessageVisitor& visit) {
  for (const BagFile& f : bag.files) {
    TA_ASSIGN_OR_RETURN(std::string bytes, readBytes(f.path, kMaxBagFileBytes));
    if (f.zstd_file) {
      TA_ASSIGN_OR_RETURN(bytes, zstdDecompress(bytes, kMaxBagFileBytes, f.path.string()));
    }
    if (f.format == StorageFormat::kMcap) {
      TA_RETURN_IF_ERROR(readMcap(bytes, f.path.string(), wanted, visit));
    } else {
      TA_RETURN_IF_ERROR(readDb3(std::move(bytes), f.path.string(), wanted, visit));
    }
  }
  return {};
}

}  // namespace ta::bag
