// The operators' web viewer as static files: the bundle that `make build`
// writes from web/ into the build folder (ServiceOptions::web_root). GET /
// is its index.html, GET /assets/{file} a file of its flat assets/ folder.
// Public: the page holds no atlas data; the API calls it makes carry the
// operator's token.
//
// Only names of [A-Za-z0-9._-] that do not start with "." are looked up, so
// no decoded segment can climb out ("..", "%2e%2e", "%2F", "\\"); the router
// never matches a path of more segments ("/assets/../x", "/assets//etc").
// A name that passes is then resolved with its symbolic links and must still
// lie inside the root's own resolved assets/ folder, so a link out of the
// root is not followed either.

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>

#include "handlers.hpp"

namespace ta::api {
namespace {

namespace fs = std::filesystem;

// The bundle is a few MB; anything much larger is not the viewer's.
constexpr std::uintmax_t kMaxStaticFileBytes = 64u << 20;
constexpr std::size_t kMaxAssetNameBytes = 128;

struct MediaType {
  std::string_view extension;
  std::string_view type;
};

constexpr std::array kMediaTypes = {
    MediaType{".html", "text/html; charset=utf-8"},
    MediaType{".js", "text/javascript; charset=utf-8"},
    MediaType{".mjs", "text/javascript; charset=utf-8"},
    MediaType{".css", "text/css; charset=utf-8"},
    MediaType{".wasm", "application/wasm"},
    MediaType{".json", "application/json"},
    MediaType{".map", "application/json"},
    MediaType{".svg", "image/svg+xml"},
    MediaType{".png", "image/png"},
    MediaType{".ico", "image/x-icon"},
    MediaType{".txt", "text/plain; charset=utf-8"},
};

std::string_view mediaTypeFor(std::string_view name) {
  for (const auto& m : kMediaTypes) {
    if (name.size() > m.extension.size() &&
        name.substr(name.size() - m.extension.size()) == m.extension) {
      return m.type;
    }
  }
  return "application/octet-stream";
}

bool isAssetName(std::string_view name) {
  if (name.empty() || name.size() > kMaxAssetNameBytes || name.front() == '.') return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

// Whether `path` is `dir` or below it; both already canonical.
bool isWithin(const fs::path& path, const fs::path& dir) {
  auto p = path.begin();
  for (auto d = dir.begin(); d != dir.end(); ++d, ++p) {
    if (p == path.end() || *p != *d) return false;
  }
  return true;
}

Error notFound(std::string_view what) {
  return Error::notFound("path", "no viewer file " + quoteInput(what));
}

// The file `relative` (a checked name) of `folder` (empty: the root itself)
// read whole, after resolving links: it must be a regular file inside that
// folder of the resolved root.
Result<std::string> readWithin(std::string_view web_root, std::string_view folder,
                               std::string_view relative) {
  if (web_root.empty()) {
    return Error::notFound("path",
                           "the web viewer is not installed: start atlasd with --web-root DIR "
                           "(the web/ folder `make build` writes into the build folder)");
  }
  std::error_code ec;
  const fs::path root = fs::canonical(fs::path(web_root), ec);
  if (ec)
    return Error::notFound("path", "the web viewer is not installed: --web-root does not exist");
  const fs::path within = folder.empty() ? root : root / folder;
  const fs::path file = fs::canonical(within / relative, ec);
  if (ec || !isWithin(file, within) || !fs::is_regular_file(file, ec)) return notFound(relative);
  const auto size = fs::file_size(file, ec);
  if (ec) return notFound(relative);
  if (size > kMaxStaticFileBytes)
    return Error::internal("path", "viewer file too large: " + quoteInput(relative));
  std::ifstream in(file, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) {
    return Error::io("path", "cannot read viewer file " + quoteInput(relative));
  }
  return bytes;
}

// Every static answer revalidates (no-cache): a rebuilt viewer is seen on
// the next load, and an unchanged file costs a 304.
Response fileResponse(const Call& call, std::string bytes, std::string_view content_type) {
  const std::string etag = contentEtag(bytes);
  Response r;
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "no-cache");
  r.headers.emplace_back("X-Content-Type-Options", "nosniff");
  if (noneMatchHits(call.request.header("if-none-match"), etag)) {
    r.status = 304;
    return r;
  }
  r.content_type = std::string(content_type);
  r.body = std::move(bytes);
  return r;
}

}  // namespace

Result<Response> getViewerIndex(const Call& call) {
  TA_ASSIGN_OR_RETURN(auto bytes, readWithin(call.web_root, "", "index.html"));
  Response r = fileResponse(call, std::move(bytes), "text/html; charset=utf-8");
  // The page keeps the operator's token in session storage: it may run only
  // its own scripts and talk only to this server. 'wasm-unsafe-eval' lets
  // the Draco decoder compile; its workers start from blob: URLs.
  r.headers.emplace_back(
      "Content-Security-Policy",
      "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; worker-src 'self' blob:; "
      "img-src 'self' data: blob:; connect-src 'self' blob: data:; style-src 'self'; "
      "object-src 'none'; base-uri 'none'; frame-ancestors 'none'");
  return r;
}

Result<Response> getViewerAsset(const Call& call) {
  const std::string& name = call.captures.at(0);
  if (!isAssetName(name)) return notFound(name);
  TA_ASSIGN_OR_RETURN(auto bytes, readWithin(call.web_root, "assets", name));
  return fileResponse(call, std::move(bytes), mediaTypeFor(name));
}

}  // namespace ta::api
