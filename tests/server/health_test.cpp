// Integration tests: a real atlasd on a loopback port, real HTTP.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/http_client.hpp"
#include "support/temp_dir.hpp"
#include "ta/core/exit_code.hpp"
#include "ta/core/version.hpp"
#include "ta/storage/atlas.hpp"
#include "tools/run_program.hpp"

namespace {

using ta::test::kAtlasd;

}  // namespace

TEST_CASE("atlasd answers the health check on keep-alive connections and stops on SIGTERM") {
  ta::test::TempDir dir;
  ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string());
  REQUIRE(server.port() != 0);
  ta::test::HttpClient client(server.port());
  for (int i = 0; i < 3; ++i) {
    const auto reply = client.request("GET", "/healthz");
    CHECK(reply.status == 200);
    CHECK(reply.content_type == "application/json");
    CHECK_THAT(reply.body, Catch::Contains("\"status\":\"ok\""));
    CHECK(reply.keep_alive);
  }
  const auto missing = client.request("GET", "/v1/nothing-here");
  CHECK(missing.status == 404);
  CHECK(missing.content_type == "application/problem+json");

  const int status = server.stop(SIGTERM);
  REQUIRE(status != -1);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(std::filesystem::exists(dir.path() / "atlas.db"));
}

TEST_CASE("atlasd enforces its size limits before reading a body") {
  ta::test::TempDir dir;
  ta::test::AtlasdProcess server(
      kAtlasd, (dir.path() / "atlas.db").string(),
      {"--body-limit-bytes", "1000", "--uri-limit-bytes", "200", "--header-limit-bytes", "2000"});
  {
    // Only the header is sent: the 413 must come without the body.
    ta::test::HttpClient client(server.port());
    client.sendRaw("PUT /v1/scans/x HTTP/1.1\r\nHost: a\r\nContent-Length: 5000000\r\n\r\n");
    const auto reply = client.read();
    CHECK(reply.status == 413);
    CHECK(reply.content_type == "application/problem+json");
  }
  {
    ta::test::HttpClient client(server.port());
    CHECK(client.request("GET", "/" + std::string(300, 'a')).status == 414);
  }
  {
    ta::test::HttpClient client(server.port());
    CHECK(client.request("GET", "/healthz", {}, {{"X-Filler", std::string(3000, 'b')}}).status ==
          431);
  }
  {
    ta::test::HttpClient client(server.port());
    client.sendRaw("NOT HTTP AT ALL\r\n\r\n");
    CHECK(client.read().status == 400);
  }
  // The server is still healthy after all of that.
  ta::test::HttpClient client(server.port());
  CHECK(client.request("GET", "/healthz").status == 200);
}

TEST_CASE("a client that sends its header too slowly is cut off") {
  ta::test::TempDir dir;
  ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string(),
                                 {"--header-timeout-ms", "300", "--idle-timeout-ms", "300"});
  ta::test::HttpClient slow(server.port());
  const auto start = std::chrono::steady_clock::now();
  slow.sendRaw("GET /healthz HTTP/1.1\r\nHost: a\r\n");  // never finishes the header
  CHECK(slow.closedByPeer());
  const auto waited = std::chrono::steady_clock::now() - start;
  CHECK(waited < std::chrono::seconds(5));

  ta::test::HttpClient idle(server.port());  // connects and says nothing
  CHECK(idle.closedByPeer());
}

TEST_CASE("atlasd --version prints the project's version and exits 0 without opening an atlas") {
  ta::test::TempDir dir;
  const auto db = dir.path() / "a.db";
  const auto run =
      ta::test::runProgram(kAtlasd, {"--version", "--db", db.string()}, std::chrono::seconds(30));
  CHECK(run.exit_code == 0);
  CHECK(run.output == "atlasd " + std::string(ta::kVersion) + "\n");
  CHECK_FALSE(std::filesystem::exists(db));
}

TEST_CASE("atlasd refuses a malformed listen address with a usage error") {
  ta::test::TempDir dir;
  const std::string cmd =
      kAtlasd + " --db " + (dir.path() / "a.db").string() + " --listen nonsense >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 2);
}

TEST_CASE(
    "atlasd refuses to start on a corrupt atlas with exit code 4, naming the damage, never "
    "'upgrade'") {
  ta::test::TempDir dir;
  const std::string sound = (dir.path() / "sound.db").string();
  REQUIRE(ta::storage::Atlas::open(sound).ok());
  const auto copyOf = [&](const std::string& name) {
    const std::string path = (dir.path() / name).string();
    std::filesystem::copy_file(sound, path);
    return path;
  };
  const auto patched = [&](const std::string& name, std::streamoff offset,
                           const std::string& bytes) {
    const std::string path = copyOf(name);
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(offset);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    REQUIRE(f);
    return path;
  };
  struct Case {
    std::string db;
    std::string expected;  // in what atlasd prints
  };
  std::vector<Case> cases;
  // The file header's user_version (offset 60) reads 9999 while the
  // atlas_info row still says the real version: this was exit 1.
  cases.push_back({patched("version.db", 60, std::string("\0\0\x27\x0f", 4)),
                   "atlasd: atlas: the file header says schema version 9999"});
  cases.push_back({patched("magic.db", 0, "SQLite format 9"), "not a database"});
  // Offset 44: SQLite's schema format number (1 to 4).
  cases.push_back(
      {patched("format.db", 44, std::string("\0\0\0\x09", 4)), "unsupported file format"});
  {
    const std::string row = copyOf("row.db");
    ta::test::rawExec(row, "UPDATE atlas_info SET value = '70' WHERE key = 'schema_version'");
    cases.push_back({row, "its schema_version row says '70'"});
  }
  for (const auto& c : cases) {
    const auto run = ta::test::runProgram(kAtlasd, {"--db", c.db, "--listen", "127.0.0.1:0"},
                                          std::chrono::seconds(30));
    INFO(c.db << ": " << run.output);
    CHECK(run.exit_code == ta::kExitCorrupt);
    CHECK(run.exit_code == 4);  // the number README's table documents
    CHECK_THAT(run.output, Catch::Contains(c.expected));
    CHECK_THAT(run.output, !Catch::Contains("upgrade"));
    CHECK_THAT(run.output, !Catch::Contains("listening"));
  }
}

TEST_CASE("atlasd has atlas ingest's meshing options and names the flag of one out of range") {
  ta::test::TempDir dir;
  const std::string log = (dir.path() / "err.txt").string();
  const std::string cmd = kAtlasd + " --db " + (dir.path() / "a.db").string() +
                          " --max-incidence-deg 80 --quantization-share 0.7 >/dev/null 2>" + log;
  const int status = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 2);
  std::ifstream in(log);
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK_THAT(err, Catch::Contains("atlasd: --quantization-share") && Catch::Contains("(0, 0.5]"));
}
