// Whole-file reads and atomic writes for point files, on POSIX calls so that
// errors carry errno's text.

#include "ta/formats/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <string>
#include <system_error>
#include <utility>

#include "ta/formats/las.hpp"
#include "ta/formats/pcd.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/text_scan.hpp"
#include "ta/formats/xyz.hpp"

namespace ta::formats {
namespace {

std::string errnoText(int err) {
  return std::error_code(err, std::generic_category()).message();
}

// Closes a descriptor on every path out of a function.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  // Closes now and reports close's error (it can carry a deferred write error).
  int release() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc;
  }

 private:
  int fd_;
};

std::string lowerAscii(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

}  // namespace

const char* pointFormatName(PointFormat format) {
  switch (format) {
    case PointFormat::kPly:
      return "PLY";
    case PointFormat::kXyz:
      return "XYZ";
    case PointFormat::kPcd:
      return "PCD";
    case PointFormat::kLas:
      return "LAS";
    case PointFormat::kLaz:
      return "LAZ";
    case PointFormat::kE57:
      return "E57";
  }
  return "?";
}

Result<PointFormat> pointFormatFromPath(const std::filesystem::path& path) {
  static constexpr std::string_view kExpected =
      "expected .ply, .xyz, .csv, .txt, .pcd or .las (.laz and .e57 are recognised, not read)";
  const std::string ext = lowerAscii(path.extension().string());
  if (ext == ".ply") return PointFormat::kPly;
  if (ext == ".xyz" || ext == ".csv" || ext == ".txt") return PointFormat::kXyz;
  if (ext == ".pcd") return PointFormat::kPcd;
  if (ext == ".las") return PointFormat::kLas;
  if (ext == ".laz") return PointFormat::kLaz;
  if (ext == ".e57") return PointFormat::kE57;
  if (ext.empty())
    return Error::unsupported(path.string(), "no file extension; " + std::string(kExpected));
  return Error::unsupported(path.string(), "unknown point file extension '" +
                                               path.extension().string() + "'; " +
                                               std::string(kExpected));
}

std::optional<PointFormat> pointFormatFromMagic(std::string_view bytes) {
  const auto starts = [&](std::string_view magic) {
    return bytes.substr(0, magic.size()) == magic;
  };
  if (starts("ply\n") || starts("ply\r\n")) return PointFormat::kPly;
  if (starts("LASF")) return isLaz(bytes) ? PointFormat::kLaz : PointFormat::kLas;
  if (starts("ASTM-E57")) return PointFormat::kE57;
  if (looksLikePcd(bytes)) return PointFormat::kPcd;
  return std::nullopt;
}

Result<PointFormat> choosePointFormat(std::string_view bytes, const std::filesystem::path& path) {
  if (const auto magic = pointFormatFromMagic(bytes)) return *magic;
  TA_ASSIGN_OR_RETURN(const PointFormat named, pointFormatFromPath(path));
  if (named == PointFormat::kXyz) return named;
  return Error::invalid(path.string(), std::string("named as ") + pointFormatName(named) +
                                           " but its first bytes are not a " +
                                           pointFormatName(named) +
                                           " header: " + text::showText(bytes.substr(0, 16)));
}

std::string e57ConversionHint() {
  return "E57 is not read here; convert it to LAS or PLY first, e.g. 'pdal translate scan.e57 "
         "scan.las' (PDAL with its E57 reader) or CloudCompare";
}

Result<PointFile> readPoints(std::string_view bytes, PointFormat format,
                             const std::optional<Pose>& T_WS) {
  PointFile out;
  out.format = format;
  switch (format) {
    case PointFormat::kPly: {
      TA_ASSIGN_OR_RETURN(out.cloud, readPly(bytes));
      break;
    }
    case PointFormat::kXyz: {
      TA_ASSIGN_OR_RETURN(out.cloud, readXyz(bytes));
      break;
    }
    case PointFormat::kPcd: {
      TA_ASSIGN_OR_RETURN(PcdCloud pcd, readPcd(bytes));
      out.cloud = std::move(pcd.cloud);
      out.T_WS = pcd.viewpoint;
      break;
    }
    case PointFormat::kLas: {
      if (!T_WS) {
        return Error::invalid("las",
                              "LAS points are in the site frame: the sensor pose T_WS must come "
                              "from a sidecar (its pose) to take them into the sensor frame");
      }
      TA_ASSIGN_OR_RETURN(out.cloud, readLas(bytes, *T_WS));
      break;
    }
    case PointFormat::kLaz:
      return Error::unsupported("laz", lazConversionHint());
    case PointFormat::kE57:
      return Error::unsupported("e57", e57ConversionHint());
  }
  return out;
}

Result<std::string> readFileBytes(const std::filesystem::path& path, std::uintmax_t max_bytes) {
  const Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return Error::io(path.string(), "cannot open: " + errnoText(errno));
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0)
    return Error::io(path.string(), "cannot stat: " + errnoText(errno));
  if (S_ISDIR(st.st_mode)) return Error::io(path.string(), "cannot read: is a directory");
  const bool regular = S_ISREG(st.st_mode);
  if (regular && static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    return Error::tooLarge(path.string(), "file is " + std::to_string(st.st_size) +
                                              " bytes, limit is " + std::to_string(max_bytes));
  }
  std::string bytes;
  if (regular) bytes.reserve(static_cast<std::size_t>(st.st_size));
  // Read to end of file rather than trusting st_size: the file may change
  // underneath us, or be a pipe.
  char buf[1 << 16];
  for (;;) {
    const ssize_t got = ::read(fd.get(), buf, sizeof(buf));
    if (got < 0) {
      if (errno == EINTR) continue;
      return Error::io(path.string(), "cannot read: " + errnoText(errno));
    }
    if (got == 0) break;
    if (bytes.size() + static_cast<std::size_t>(got) > max_bytes) {
      return Error::tooLarge(path.string(),
                             "file is over the limit of " + std::to_string(max_bytes) + " bytes");
    }
    bytes.append(buf, static_cast<std::size_t>(got));
  }
  return bytes;
}

Result<PointFile> readPointFile(const std::filesystem::path& path,
                                const std::optional<Pose>& T_WS) {
  TA_ASSIGN_OR_RETURN(const std::string bytes, readFileBytes(path));
  Result<PointFile> read = [&]() -> Result<PointFile> {
    TA_ASSIGN_OR_RETURN(const PointFormat format, choosePointFormat(bytes, path));
    return readPoints(bytes, format, T_WS);
  }();
  if (!read.ok()) {
    // Say which file, keeping the parser's "ply: byte 12".
    Error error = std::move(read).takeError();
    if (error.where != path.string()) error.where = path.string() + ": " + error.where;
    return error;
  }
  return read;
}

Result<PointCloud> readPointFile(const std::filesystem::path& path) {
  TA_ASSIGN_OR_RETURN(PointFile file, readPointFile(path, std::nullopt));
  return std::move(file.cloud);
}

Status writeFileBytes(const std::filesystem::path& path, std::string_view bytes) {
  if (path.filename().empty()) return Error::io(path.string(), "not a file name");
  const std::filesystem::path dir =
      path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  // Same directory, so rename() is atomic; O_EXCL with a unique name so two
  // writers never share a temporary file.
  static std::atomic<unsigned> counter{0};
  const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
  std::filesystem::path tmp;
  int raw_fd = -1;
  for (int attempt = 0; attempt < 16 && raw_fd < 0; ++attempt) {
    // Appended piecewise: GCC 12 at -O3 misreads `"." + string` as an
    // overlapping copy (-Wrestrict) and warnings are errors.
    std::string name = ".";
    name += path.filename().string();
    name += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(stamp) + "." +
            std::to_string(counter.fetch_add(1));
    tmp = dir / name;
    raw_fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (raw_fd < 0 && errno != EEXIST) {
      return Error::io(path.string(), "cannot create temporary file: " + errnoText(errno));
    }
  }
  if (raw_fd < 0) return Error::io(path.string(), "cannot create a unique temporary file");
  Fd fd(raw_fd);
  const auto fail = [&](const std::string& what, int err) -> Status {
    ::unlink(tmp.c_str());
    return Error::io(path.string(), what + ": " + errnoText(err));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t put = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
    if (put < 0) {
      if (errno == EINTR) continue;
      return fail("cannot write", errno);
    }
    done += static_cast<std::size_t>(put);
  }
  if (::fsync(fd.get()) != 0) return fail("cannot fsync", errno);
  if (fd.release() != 0) return fail("cannot close", errno);
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("cannot rename into place", errno);
  // Make the rename itself durable; a directory that cannot be opened or
  // synced (some file systems) leaves the data written, so this is best effort.
  const Fd dir_fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir_fd.get() >= 0) (void)::fsync(dir_fd.get());
  return {};
}

}  // namespace ta::formats
