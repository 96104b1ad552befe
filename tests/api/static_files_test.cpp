#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "api/api_fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"

using ta::test::ApiHarness;
using ta::test::problemOf;
using ta::test::TempDir;

namespace {

namespace fs = std::filesystem;

void writeFile(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// A viewer bundle as `make build` lays it out, beside a secret that no
// request may reach: <tmp>/secret.txt next to <tmp>/web/.
struct Bundle {
  TempDir dir;
  fs::path root = dir.path() / "web";
  Bundle() {
    writeFile(root / "index.html", "<!doctype html><title>viewer</title>");
    writeFile(root / "assets" / "viewer.js", "console.log('viewer');");
    writeFile(root / "assets" / "viewer.css", "body{}");
    writeFile(root / "assets" / "draco_decoder.wasm", std::string("\0asm\1\0\0\0", 8));
    writeFile(root / "assets" / "notes.unknown", "bytes");
    writeFile(root / "assets" / ".hidden", "hidden");
    writeFile(root / "secret.txt", "root-level, not an asset");
    writeFile(dir.path() / "secret.txt", "outside the root");
  }
  ta::api::ServiceOptions options() const {
    ta::api::ServiceOptions o;
    o.web_root = root.string();
    return o;
  }
};

using ta::test::headerOf;

}  // namespace

TEST_CASE("GET / serves the viewer's index.html to anyone, with an ETag that revalidates") {
  const Bundle bundle;
  const ApiHarness api(bundle.options());  // anonymous reads are off
  const auto r = api.callAnonymous("GET", "/");
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "text/html; charset=utf-8");
  CHECK(r.body == "<!doctype html><title>viewer</title>");
  CHECK(headerOf(r, "Cache-Control") == "no-cache");
  CHECK(headerOf(r, "Content-Security-Policy").find("default-src 'self'") != std::string::npos);
  const std::string etag = headerOf(r, "ETag");
  REQUIRE(etag.size() > 2);
  CHECK(etag.front() == '"');

  const auto again = api.callAnonymous("GET", "/", {{"if-none-match", etag}});
  CHECK(again.status == 304);
  CHECK(again.body.empty());
  CHECK(headerOf(again, "ETag") == etag);
  CHECK(api.callAnonymous("GET", "/", {{"if-none-match", "\"other\""}}).status == 200);
  CHECK(api.callAnonymous("HEAD", "/").status == 200);
  CHECK(api.callAnonymous("POST", "/").status == 405);

  // A new build is a new tag.
  writeFile(bundle.root / "index.html", "<!doctype html><title>viewer 2</title>");
  const auto rebuilt = api.callAnonymous("GET", "/", {{"if-none-match", etag}});
  CHECK(rebuilt.status == 200);
  CHECK(headerOf(rebuilt, "ETag") != etag);
}

TEST_CASE("GET /assets/{file} serves the bundle's files with their media types") {
  const Bundle bundle;
  const ApiHarness api(bundle.options());
  const auto js = api.callAnonymous("GET", "/assets/viewer.js");
  REQUIRE(js.status == 200);
  CHECK(js.content_type == "text/javascript; charset=utf-8");
  CHECK(js.body == "console.log('viewer');");
  CHECK(headerOf(js, "X-Content-Type-Options") == "nosniff");
  CHECK(api.callAnonymous("GET", "/assets/viewer.css").content_type == "text/css; charset=utf-8");
  const auto wasm = api.callAnonymous("GET", "/assets/draco_decoder.wasm");
  CHECK(wasm.content_type == "application/wasm");
  CHECK(wasm.body.size() == 8);
  CHECK(api.callAnonymous("GET", "/assets/notes.unknown").content_type ==
        "application/octet-stream");
  // A sent token is not needed, and not in the way.
  CHECK(api.get("/assets/viewer.js").status == 200);
  const auto tagged =
      api.callAnonymous("GET", "/assets/viewer.js", {{"if-none-match", headerOf(js, "ETag")}});
  CHECK(tagged.status == 304);
}

TEST_CASE("unknown viewer files answer 404 as problem+json") {
  const Bundle bundle;
  const ApiHarness api(bundle.options());
  problemOf(api.callAnonymous("GET", "/assets/missing.js"), 404);
  problemOf(api.callAnonymous("GET", "/index.html"), 404);  // the page is "/", not a file name
  problemOf(api.callAnonymous("GET", "/assets"), 404);
  problemOf(api.callAnonymous("GET", "/assets/"), 404);
  fs::create_directories(bundle.root / "assets" / "folder");
  problemOf(api.callAnonymous("GET", "/assets/folder"), 404);  // a directory is not a file
}

TEST_CASE("no request target reaches a file outside the viewer's assets folder") {
  const Bundle bundle;
  const ApiHarness api(bundle.options());
  const char* const targets[] = {
      "/assets/..",
      "/assets/../secret.txt",
      "/assets/../../secret.txt",
      "/../secret.txt",
      "/assets/%2e%2e",
      "/assets/%2E%2E",
      "/assets/%2e%2e%2fsecret.txt",
      "/assets/..%2fsecret.txt",
      "/assets/..%2F..%2Fsecret.txt",
      "/assets/..%5csecret.txt",
      "/assets/%2fetc%2fpasswd",
      "/assets//etc/passwd",
      "/assets/%2Fetc%2Fpasswd",
      "/assets/.hidden",
      "/assets/secret.txt%00.js",
      "/assets/viewer.js%2f",
      "/assets/C:%5cwindows",
      "/assets/%252e%252e%252fsecret.txt",
  };
  for (const auto* target : targets) {
    INFO(target);
    const auto r = api.callAnonymous("GET", target);
    CHECK(r.status >= 400);
    CHECK(r.status < 500);
    CHECK(r.body.find("outside the root") == std::string::npos);
    CHECK(r.body.find("root-level") == std::string::npos);
  }
}

TEST_CASE("a symbolic link out of the viewer's folder is not followed") {
  const Bundle bundle;
  const ApiHarness api(bundle.options());
  fs::create_symlink(bundle.dir.path() / "secret.txt", bundle.root / "assets" / "escape.js");
  fs::create_symlink(bundle.root / "secret.txt", bundle.root / "assets" / "up.js");
  fs::create_symlink("/etc/hostname", bundle.root / "assets" / "host.txt");
  problemOf(api.callAnonymous("GET", "/assets/escape.js"), 404);
  problemOf(api.callAnonymous("GET", "/assets/up.js"), 404);
  problemOf(api.callAnonymous("GET", "/assets/host.txt"), 404);
  // A link that stays inside the assets folder is an ordinary file.
  fs::create_symlink(bundle.root / "assets" / "viewer.js", bundle.root / "assets" / "alias.js");
  CHECK(api.callAnonymous("GET", "/assets/alias.js").status == 200);
}

TEST_CASE("an assets folder that is itself a link out of the root serves nothing") {
  TempDir dir;
  writeFile(dir.path() / "elsewhere" / "viewer.js", "elsewhere");
  writeFile(dir.path() / "web" / "index.html", "page");
  fs::create_directory_symlink(dir.path() / "elsewhere", dir.path() / "web" / "assets");
  ta::api::ServiceOptions options;
  options.web_root = (dir.path() / "web").string();
  const ApiHarness api(options);
  CHECK(api.callAnonymous("GET", "/").status == 200);
  problemOf(api.callAnonymous("GET", "/assets/viewer.js"), 404);
}

TEST_CASE("without a web root, / and /assets answer 404 naming --web-root") {
  const ApiHarness api;
  const auto body = problemOf(api.callAnonymous("GET", "/"), 404);
  CHECK(body["detail"].get<std::string>().find("--web-root") != std::string::npos);
  problemOf(api.callAnonymous("GET", "/assets/viewer.js"), 404);

  ta::api::ServiceOptions options;
  options.web_root = "/nonexistent/terrain-atlas-web";
  const ApiHarness missing(options);
  problemOf(missing.callAnonymous("GET", "/"), 404);
}
