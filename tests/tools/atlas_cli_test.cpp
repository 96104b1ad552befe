// The storage and token commands of `atlas` as a user runs them: exit codes, messages,
// and that bad input changes nothing.

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/core/version.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/dem.hpp"
#include "ta/storage/tokens.hpp"
#include "tools/run_atlas.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;

namespace {

constexpr std::chrono::seconds kCliTimeout{120};

}  // namespace

TEST_CASE("atlas --version prints the project's version and exits 0") {
  const auto run = runAtlas({"--version"}, kCliTimeout);
  CHECK(run.exit_code == 0);
  CHECK(run.output == "atlas " + std::string(ta::kVersion) + "\n");
  // The version is CMake's project version: three numbers.
  CHECK_THAT(std::string(ta::kVersion), Catch::Matches("[0-9]+\\.[0-9]+\\.[0-9]+"));
}

TEST_CASE(
    "atlas ingest fills an atlas from a campaign folder that atlas check passes, and skips it the "
    "second time") {
  ta::test::TempDir dir;
  const auto campaign = dir.path() / "c";
  ta::sim::CampaignParams params;
  params.scan_count = 4;
  params.lidar.target_points = 5000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());
  REQUIRE(ta::sim::writeDem(ta::test::site(), 1.0, campaign).ok());
  const std::string db = (dir.path() / "a.db").string();

  const auto first = runAtlas(
      {"ingest", campaign.string(), "--db", db, "--target-ratio", "0.8", "--no-prove-surface"},
      kCliTimeout);
  INFO(first.output);
  CHECK(exitCode(first) == 0);
  CHECK_THAT(first.output, Catch::Contains("4 stored, 0 skipped"));
  const auto dem =
      runAtlas({"dem", "import", (campaign / "dem.asc").string(), "--db", db}, kCliTimeout);
  CHECK(exitCode(dem) == 0);
  // Ingested with --no-prove-surface: one-way only, which check lists but
  // does not count as a problem.
  const auto check = runAtlas({"check", "--db", db}, kCliTimeout);
  CHECK(exitCode(check) == 0);
  CHECK_THAT(
      check.output,
      Catch::Contains("ok (4 submaps, 4 raw scans checked, 1 DEM tiles checked, 0 problems, "));
  std::size_t one_way = 0;
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    const auto page = (*atlas)->querySubmaps({});
    REQUIRE(page.ok());
    for (const auto& s : page->submaps) {
      if (s.surface_error_m) continue;
      ++one_way;
      CHECK_THAT(check.output, Catch::Contains("submap " + std::to_string(s.id.value) +
                                               ": warning: one-way only"));
    }
  }
  CHECK(one_way == 4);
  CHECK_THAT(check.output, Catch::Contains(std::to_string(one_way) + " one-way only)"));
  const auto info = runAtlas({"info", "--db", db}, kCliTimeout);
  CHECK_THAT(info.output,
             Catch::Contains("submaps: 4\n") && Catch::Contains("dem: 60 x 30 cells of 1 m"));

  const auto again = runAtlas({"ingest", campaign.string(), "--db", db}, kCliTimeout);
  CHECK(exitCode(again) == 0);
  CHECK_THAT(again.output, Catch::Contains("0 stored, 4 skipped"));

  auto atlas = ta::storage::Atlas::open(db);
  REQUIRE(atlas.ok());
  auto page = (*atlas)->querySubmaps({});
  REQUIRE(page->submaps.size() == 4);
  for (const auto& s : page->submaps) {
    CHECK(s.target_ratio == 0.8);
    CHECK(s.measured_error_m <= 0.015);
  }
}

TEST_CASE("atlas worker refuses bad usage naming the flag, and an atlas that is not there") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  const auto no_db = runAtlas({"worker"}, kCliTimeout);
  CHECK(exitCode(no_db) == 2);
  CHECK_THAT(no_db.output, Catch::Contains("--db"));
  const auto bad_lease = runAtlas({"worker", "--db", db, "--lease-s", "0.05"}, kCliTimeout);
  CHECK(exitCode(bad_lease) == 2);
  CHECK_THAT(bad_lease.output, Catch::Contains("--lease-s"));
  const auto missing = runAtlas({"worker", "--db", db}, kCliTimeout);
  CHECK(exitCode(missing) == 3);
  CHECK_FALSE(std::filesystem::exists(db));  // a worker never makes an atlas
}

TEST_CASE(
    "atlas ingest and dem import refuse bad usage and bad files with exit 2, naming the problem") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  const auto no_db = runAtlas({"ingest", dir.path().string()}, kCliTimeout);
  CHECK(exitCode(no_db) == 2);
  CHECK_THAT(no_db.output, Catch::Contains("--db"));
  const auto bad_ratio =
      runAtlas({"ingest", dir.path().string(), "--db", db, "--target-ratio", "1.5"}, kCliTimeout);
  CHECK(exitCode(bad_ratio) == 2);
  CHECK_THAT(bad_ratio.output, Catch::Contains("--target-ratio"));
  const auto empty = runAtlas({"ingest", dir.path().string(), "--db", db}, kCliTimeout);
  CHECK(exitCode(empty) == 3);
  CHECK_THAT(empty.output, Catch::Contains("no scans here"));

  std::ofstream(dir.path() / "bad.asc")
      << "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3\n";
  const auto dem =
      runAtlas({"dem", "import", (dir.path() / "bad.asc").string(), "--db", db}, kCliTimeout);
  CHECK(exitCode(dem) == 2);
  CHECK_THAT(dem.output, Catch::Contains("bad.asc: dem: line 6"));
  CHECK_FALSE(std::filesystem::exists(db));  // nothing was created for a file that did not parse
}

TEST_CASE("atlas check exits 4 and names the submap whose blob is damaged") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  ta::SubmapId id;
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    ta::test::addSquare(**atlas, 1, ta::test::poseAt(0, 0));
    id = ta::test::addSquare(**atlas, 2, ta::test::poseAt(5, 0)).id;
  }
  CHECK(exitCode(runAtlas({"check", "--db", db}, kCliTimeout)) == 0);
  ta::test::flipBlobByte(db, "submap_meshes", "mesh_draco", id.value, 5);
  const auto check = runAtlas({"check", "--db", db}, kCliTimeout);
  CHECK(exitCode(check) == 4);
  CHECK_THAT(check.output, Catch::Contains("submap " + std::to_string(id.value) +
                                           ": mesh blob fails its checksum"));
  CHECK_THAT(check.output, Catch::Contains("CORRUPT"));
  const auto missing = runAtlas({"check", "--db", (dir.path() / "none.db").string()}, kCliTimeout);
  CHECK(exitCode(missing) == 5);
  CHECK_FALSE(std::filesystem::exists(dir.path() / "none.db"));
}

TEST_CASE(
    "atlas check exits 4 and names what is damaged: a DEM tile, a submap row's small blobs, a "
    "model, the SQLite header, the schema version") {
  ta::test::TempDir dir;
  const std::string sound = (dir.path() / "sound.db").string();
  {
    auto atlas = ta::storage::Atlas::open(sound);
    REQUIRE(atlas.ok());
    ta::test::addSquare(**atlas, 1, ta::test::poseAt(0, 0));
    ta::DemGrid g;
    g.cell_m = 1;
    g.ncols = 300;  // two tiles: (0, 0) and (256, 0)
    g.nrows = 4;
    g.heights_m.assign(g.ncols * g.nrows, 2.5f);
    REQUIRE((*atlas)->importDem(g, "flat.asc").ok());
  }
  const auto sound_check = runAtlas({"check", "--db", sound}, kCliTimeout);
  CHECK(exitCode(sound_check) == 0);
  CHECK_THAT(sound_check.output, Catch::Contains("1 submaps, 1 raw scans checked, 2 DEM tiles"));
  const auto copyOf = [&](const std::string& name) {
    const std::string path = (dir.path() / name).string();
    std::filesystem::copy_file(sound, path);
    return path;
  };
  const auto patch = [](const std::string& path, std::streamoff offset, const std::string& bytes) {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(offset);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    REQUIRE(f);
  };
  struct Case {
    std::string name;
    std::string expected;  // in the output
  };
  std::vector<Case> cases;
  {
    const std::string db = copyOf("tile.db");
    ta::test::flipDemTileByte(db, 256, 0, 7);
    cases.push_back({db, "dem tile (256, 0): heights fail their checksum"});
  }
  {
    // The lowest byte of an area fraction: the histogram still adds up, so
    // only the row's checksum (schema/0008) tells; this was exit 0.
    const std::string db = copyOf("histogram.db");
    ta::test::flipBlobByte(db, "submaps", "slope_area_fraction", 1, 0);
    cases.push_back({db, "submap 1: pose covariance or slope histograms fail their checksum"});
  }
  {
    // A byte of the classification model's parameters: check read no model; this was exit 0.
    const std::string db = copyOf("model.db");
    ta::test::flipBlobByte(db, "class_models", "params", 1, 0);
    cases.push_back({db, "model 1: parameters fail their checksum"});
  }
  {
    // Offset 44: the schema format number (1 to 4); SQLite answers a plain
    // error for it, which was exit 1.
    const std::string db = copyOf("format.db");
    patch(db, 44, std::string("\0\0\0\x09", 4));
    cases.push_back({db, "unsupported file format"});
  }
  {
    // Truncated to nothing: SQLite reads an empty file as an empty database,
    // which read-only was "schema version 0" and exit 2.
    const std::string db = (dir.path() / "empty.db").string();
    std::ofstream(db).close();
    cases.push_back({db, "holds no atlas: an empty database"});
  }
  {
    const std::string db = copyOf("magic.db");
    patch(db, 0, "SQLite format 9");
    cases.push_back({db, "not a database"});
  }
  {
    // Offset 60: PRAGMA user_version. 9999 was exit 2 ("read-only atlas is at
    // schema version 9999"), and atlasd said to upgrade.
    const std::string db = copyOf("version.db");
    patch(db, 60, std::string("\0\0\x27\x0f", 4));
    cases.push_back({db, "the file header says schema version 9999, newer than this program's"});
  }
  {
    const std::string db = copyOf("lower.db");
    patch(db, 60, std::string("\0\0\0\x02", 4));
    cases.push_back({db, "the file header says schema version 2 but its tables are those of"});
  }
  {
    const std::string db = copyOf("row.db");
    ta::test::rawExec(db, "UPDATE atlas_info SET value = '70' WHERE key = 'schema_version'");
    cases.push_back({db, "its schema_version row says '70'"});
  }
  for (const auto& c : cases) {
    const auto check = runAtlas({"check", "--db", c.name}, kCliTimeout);
    INFO(c.name << ": " << check.output);
    CHECK(exitCode(check) == 4);
    CHECK_THAT(check.output, Catch::Contains(c.expected));
    CHECK_THAT(check.output, !Catch::Contains("upgrade"));
  }
}

TEST_CASE(
    "atlas token create prints a token once that authenticates, list never shows it, revoke ends "
    "it") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  const auto created = runAtlas(
      {"token", "create", "--db", db, "--role", "rover", "--name", "rover-1"}, kCliTimeout);
  INFO(created.output);
  REQUIRE(exitCode(created) == 0);
  // The token is the first line (stdout); the note after it went to stderr.
  const std::string token = created.output.substr(0, created.output.find('\n'));
  CHECK(ta::storage::looksLikeToken(token));
  CHECK_THAT(created.output, Catch::Contains("created rover token 'rover-1'"));
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    const auto found = (*atlas)->findToken(ta::storage::tokenDigest(token));
    REQUIRE(found.ok());
    REQUIRE(found->has_value());
    CHECK((*found)->name == "rover-1");
    CHECK((*found)->role == ta::storage::Role::kRover);
  }
  const auto ops = runAtlas(
      {"token", "create", "--db", db, "--role", "operator", "--name", "ops-alice"}, kCliTimeout);
  REQUIRE(exitCode(ops) == 0);

  const auto list = runAtlas({"token", "list", "--db", db}, kCliTimeout);
  CHECK(exitCode(list) == 0);
  CHECK_THAT(list.output, Catch::Matches("(.|\n)*rover-1 +rover +20[0-9-]+T[0-9:.]+Z +-\n(.|\n)*"));
  CHECK_THAT(list.output, Catch::Contains("ops-alice") && Catch::Contains("operator"));
  CHECK_THAT(list.output, !Catch::Contains(token) && !Catch::Contains(token.substr(3, 12)));

  CHECK(exitCode(runAtlas({"token", "revoke", "--db", db, "--name", "rover-1"}, kCliTimeout)) == 0);
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    const auto found = (*atlas)->findToken(ta::storage::tokenDigest(token));
    REQUIRE(found.ok());
    CHECK_FALSE(found->has_value());
  }
  const auto after = runAtlas({"token", "list", "--db", db}, kCliTimeout);
  CHECK_THAT(after.output,
             Catch::Matches("(.|\n)*rover-1 +rover +[0-9TZ:.-]+ +20[0-9-]+T[0-9:.]+Z\n(.|\n)*"));

  // The name stays taken; a label gives the rover a new token.
  CHECK(exitCode(runAtlas({"token", "create", "--db", db, "--role", "rover", "--name", "rover-1"},
                          kCliTimeout)) == 1);
  CHECK(exitCode(runAtlas({"token", "create", "--db", db, "--role", "rover", "--name", "rover-1@2"},
                          kCliTimeout)) == 0);
}

TEST_CASE("atlas token refuses bad roles, names and unknown tokens with their exit codes") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  const auto role =
      runAtlas({"token", "create", "--db", db, "--role", "boss", "--name", "x"}, kCliTimeout);
  CHECK(exitCode(role) == 2);
  CHECK_THAT(role.output, Catch::Contains("--role"));
  const auto name =
      runAtlas({"token", "create", "--db", db, "--role", "admin", "--name", "a b"}, kCliTimeout);
  CHECK(exitCode(name) == 2);
  CHECK_THAT(name.output, Catch::Contains("--name"));
  CHECK_FALSE(std::filesystem::exists(db));  // bad usage creates nothing
  CHECK(exitCode(runAtlas({"token", "create", "--db", db, "--role", "admin"}, kCliTimeout)) == 2);
  CHECK(exitCode(runAtlas({"token", "list", "--db", db}, kCliTimeout)) == 5);  // no atlas there
  CHECK(exitCode(runAtlas({"token", "create", "--db", db, "--role", "admin", "--name", "root"},
                          kCliTimeout)) == 0);
  const auto unknown = runAtlas({"token", "revoke", "--db", db, "--name", "nobody"}, kCliTimeout);
  CHECK(exitCode(unknown) == 3);
  CHECK_THAT(unknown.output, Catch::Contains("nobody"));
}

TEST_CASE("atlas simulate --at gives scans at other poses other scan ids, the same ones again") {
  ta::test::TempDir dir;
  const auto idOf = [&](const std::string& folder, const std::string& at) {
    const auto out = dir.path() / folder;
    const auto sim = runAtlas(
        {"simulate", "--out", out.string(), "--at", at, "--points", "3000", "--threads", "1"},
        kCliTimeout);
    INFO(sim.output);
    REQUIRE(exitCode(sim) == 0);
    std::ifstream in(out / "scan_000.json");
    const std::string sidecar(std::istreambuf_iterator<char>(in), {});
    const auto key = sidecar.find("\"scan_id\"");
    REQUIRE(key != std::string::npos);
    const auto open = sidecar.find('"', sidecar.find(':', key));
    return sidecar.substr(open + 1, sidecar.find('"', open + 1) - open - 1);
  };
  const std::string a = idOf("a", "22,15,0");
  CHECK(a.size() == 36);
  CHECK(idOf("a2", "22,15,0") == a);
  CHECK(idOf("b", "50,5,90") != a);
}

TEST_CASE(
    "atlas simulate writes the --rover_id it is given (--rover-id its alias) into the sidecar") {
  ta::test::TempDir dir;
  for (const char* flag : {"--rover_id", "--rover-id"}) {
    const auto out = dir.path() / (std::string(flag) == "--rover_id" ? "a" : "b");
    const auto sim = runAtlas({"simulate", "--out", out.string(), "--at", "22,15,0", "--points",
                               "1000", "--threads", "1", flag, "curiosity-2"},
                              kCliTimeout);
    INFO(sim.output);
    REQUIRE(exitCode(sim) == 0);
    std::ifstream in(out / "scan_000.json");
    const std::string sidecar(std::istreambuf_iterator<char>(in), {});
    CHECK_THAT(sidecar, Catch::Contains("\"curiosity-2\""));
  }
}

TEST_CASE("atlas mesh writes the same mesh for any --threads, and refuses --threads 0 naming it") {
  ta::test::TempDir dir;
  const auto scans = dir.path() / "s";
  const auto sim = runAtlas(
      {"simulate", "--out", scans.string(), "--at", "30,6,60", "--points", "20000", "--pan"},
      kCliTimeout);
  INFO(sim.output);
  REQUIRE(exitCode(sim) == 0);
  const std::string scan = (scans / "scan_000.ply").string(),
                    sidecar = (scans / "scan_000.json").string();
  const auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  std::string first;
  for (const char* threads : {"1", "2", "3"}) {
    const auto out = dir.path() / (std::string("m") + threads + ".ply");
    const auto run =
        runAtlas({"mesh", scan, "--sidecar", sidecar, "-o", out.string(), "--threads", threads},
                 kCliTimeout);
    INFO(run.output);
    REQUIRE(exitCode(run) == 0);
    const std::string bytes = slurp(out);
    CHECK(bytes.size() > 1000);
    if (first.empty()) first = bytes;
    CHECK(bytes == first);
  }
  const auto bad = runAtlas({"mesh", scan, "-o", (dir.path() / "x.ply").string(), "--threads", "0"},
                            kCliTimeout);
  CHECK(exitCode(bad) == 2);
  CHECK_THAT(bad.output, Catch::Contains("--threads"));
  CHECK_FALSE(std::filesystem::exists(dir.path() / "x.ply"));
}

TEST_CASE(
    "atlas ingest stores both directions by default and atlas check then finds no one-way "
    "submap") {
  ta::test::TempDir dir;
  const auto campaign = dir.path() / "c";
  ta::sim::CampaignParams params;
  params.scan_count = 2;
  params.lidar.target_points = 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());
  const std::string db = (dir.path() / "a.db").string();
  const auto ingest = runAtlas({"ingest", campaign.string(), "--db", db}, kCliTimeout);
  INFO(ingest.output);
  REQUIRE(exitCode(ingest) == 0);
  const auto check = runAtlas({"check", "--db", db}, kCliTimeout);
  INFO(check.output);
  CHECK(exitCode(check) == 0);
  CHECK_THAT(check.output, Catch::Contains("0 problems, 0 one-way only)"));
  auto atlas = ta::storage::Atlas::open(db);
  REQUIRE(atlas.ok());
  const auto page = (*atlas)->querySubmaps({});
  REQUIRE(page->submaps.size() == 2);
  for (const auto& s : page->submaps) {
    REQUIRE(s.surface_error_m.has_value());
    CHECK(*s.surface_error_m > s.quantization_error_m);
  }
}

TEST_CASE(
    "atlas mesh reports both directions in its summary and --stats, and says direction (b) is "
    "unknown with --no-prove-surface") {
  ta::test::TempDir dir;
  const auto scans = dir.path() / "s";
  const auto sim = runAtlas(
      {"simulate", "--out", scans.string(), "--at", "30,6,60", "--points", "3000"}, kCliTimeout);
  INFO(sim.output);
  REQUIRE(exitCode(sim) == 0);
  const std::string scan = (scans / "scan_000.ply").string(),
                    sidecar = (scans / "scan_000.json").string();
  const auto statsOf = [&](const char* name, bool prove) {
    const auto stats = dir.path() / name;
    std::vector<std::string> args = {"mesh",    scan,          "--sidecar",
                                     sidecar,   "-o",          (dir.path() / "m.ply").string(),
                                     "--stats", stats.string()};
    args.push_back(prove ? "--prove-surface" : "--no-prove-surface");
    const auto run = runAtlas(args, kCliTimeout);
    INFO(run.output);
    REQUIRE(exitCode(run) == 0);
    CHECK_THAT(run.output, prove ? Catch::Contains("surface error proven")
                                 : Catch::Contains("surface error not proven"));
    std::ifstream in(stats);
    return nlohmann::json::parse(in);
  };
  const auto proven = statsOf("proven.json", true);
  const auto& counts = proven.at("counts");
  CHECK(counts.at("point_error_m") == counts.at("measured_max_error_m"));
  REQUIRE(counts.at("surface_error_m").is_number());
  CHECK(counts.at("surface_error_m").get<double>() >=
        proven.at("decimation").at("surface_error_attained_m").get<double>());
  CHECK(counts.at("surface_error_m").get<double>() > 0);
  const auto plain = statsOf("plain.json", false);
  // Proving changes the mesh (the collapse loop's check, the repair), so
  // only the bound, not the value, is shared.
  CHECK(plain.at("counts").at("point_error_m").get<double>() <= 0.015);
  CHECK(counts.at("point_error_m").get<double>() <= 0.015);
  CHECK(plain.at("counts").at("surface_error_m").is_null());
}

TEST_CASE("atlas check exits 4 and names each row made out of bounds by hand") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  ta::SubmapId a, b;
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    a = ta::test::addSquare(**atlas, 1, ta::test::poseAt(0, 0)).id;
    b = ta::test::addSquare(**atlas, 2, ta::test::poseAt(5, 0)).id;
    ta::storage::GraphEdge e;
    e.from = a;
    e.to = b;
    e.T_from_to = ta::test::poseAt(5, 0, 0);
    e.source = "icp";
    REQUIRE((*atlas)->addGraphEdge(e).ok());
  }
  CHECK(exitCode(runAtlas({"check", "--db", db}, kCliTimeout)) == 0);
  // What a pose of t = [1e308, 0, 0] left before the bounds: a pose, a box
  // (and R*Tree row) far beyond the site; and an edge with a non-unit q.
  ta::test::rawExec(
      db, "UPDATE submaps SET tx_m = 1e308, max_x_m = 1e308 WHERE id = " + std::to_string(a.value));
  ta::test::rawExec(db,
                    "UPDATE submaps SET min_y_m = -9e999 WHERE id = " + std::to_string(b.value));
  ta::test::rawExec(db, "UPDATE graph_edges SET qw = 3");
  const auto check = runAtlas({"check", "--db", db}, kCliTimeout);
  CHECK(exitCode(check) == 4);
  CHECK_THAT(check.output,
             Catch::Contains("submap " + std::to_string(a.value) + ": out of bounds: pose.t"));
  CHECK_THAT(check.output,
             Catch::Contains("submap " + std::to_string(a.value) + ": out of bounds: bbox"));
  CHECK_THAT(check.output,
             Catch::Contains("submap " + std::to_string(b.value) + ": out of bounds: bbox"));
  CHECK_THAT(check.output, Catch::Contains(": out of bounds: T_from_to.q"));
  CHECK_THAT(check.output, Catch::Contains("CORRUPT"));
}

TEST_CASE(
    "atlas site set anchors the site that atlas info and site show print, and refuses a CRS of "
    "another body naming --crs") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  REQUIRE(exitCode(runAtlas({"token", "create", "--db", db, "--role", "admin", "--name", "root"},
                            kCliTimeout)) == 0);
  const auto set = runAtlas({"site", "set", "--db", db, "--body", "Mars", "--lat", "18.4447",
                             "--lon", "77.4508", "--height", "-2569", "--name", "jezero"},
                            kCliTimeout);
  INFO(set.output);
  REQUIRE(exitCode(set) == 0);
  const auto info = runAtlas({"info", "--db", db}, kCliTimeout);
  CHECK_THAT(
      info.output,
      Catch::Contains("site: jezero on Mars at 18.4447, 77.4508, -2569 m, crs IAU_2015:49900"));
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"--body", "Mars", "--crs", "EPSG:4326"},
        {"--body", "Moon", "--crs", "IAU_2015:49900"},
        {"--body", "Earth", "--crs", "EPSG:0"},
        {"--body", "Earth", "--crs", "nonsense"}}) {
    std::vector<std::string> args = {"site", "set",   "--db", db,         "--lat",
                                     "1",    "--lon", "2",    "--height", "0"};
    args.insert(args.end(), bad.begin(), bad.end());
    const auto refused = runAtlas(args, kCliTimeout);
    INFO(refused.output);
    CHECK(exitCode(refused) == 2);
    CHECK_THAT(refused.output, Catch::Contains("--crs"));
  }
  const auto venus = runAtlas(
      {"site", "set", "--db", db, "--body", "Venus", "--lat", "1", "--lon", "2", "--height", "0"},
      kCliTimeout);
  CHECK(exitCode(venus) == 2);
  CHECK_THAT(venus.output, Catch::Contains("--body"));
  // Nothing refused changed the anchor.
  const auto show = runAtlas({"site", "show", "--db", db}, kCliTimeout);
  CHECK_THAT(show.output,
             Catch::Contains("site: jezero") && Catch::Contains("crs: IAU_2015:49900"));
  const auto earth = runAtlas({"site", "set", "--db", db, "--body", "Earth", "--lat", "45.5206",
                               "--lon=-73.3925", "--height", "30", "--crs", "epsg:32618"},
                              kCliTimeout);
  INFO(earth.output);
  REQUIRE(exitCode(earth) == 0);
  CHECK_THAT(runAtlas({"site", "show", "--db", db}, kCliTimeout).output,
             Catch::Contains("crs: EPSG:32618"));
}

TEST_CASE(
    "atlas levels sets and shows the atlas's levels of detail, atlas ingest makes them and atlas "
    "info lists them") {
  ta::test::TempDir dir;
  const auto campaign = dir.path() / "c";
  ta::sim::CampaignParams params;
  params.scan_count = 1;
  params.lidar.target_points = 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());
  const std::string db = (dir.path() / "a.db").string();
  // None by default; set on a new atlas before its first ingest (it makes it).
  REQUIRE(exitCode(runAtlas({"levels", "set", "--db", db, "--max-errors-m", "0.05,0.2,1"},
                            kCliTimeout)) == 0);
  REQUIRE(exitCode(runAtlas({"ingest", campaign.string(), "--db", db}, kCliTimeout)) == 0);
  const auto shown = runAtlas({"levels", "show", "--db", db}, kCliTimeout);
  CHECK(exitCode(shown) == 0);
  CHECK_THAT(shown.output, Catch::Contains("level_max_errors_m: 0.05 0.2 1"));
  const auto info = runAtlas({"info", "--db", db, "--submap", "1"}, kCliTimeout);
  INFO(info.output);
  CHECK(exitCode(info) == 0);
  CHECK_THAT(info.output, Catch::Contains("level 0.015 (own):"));
  CHECK_THAT(info.output, Catch::Contains("level 0.2:"));
  CHECK_THAT(info.output, Catch::Contains("level 1:"));
  // Refused, naming the flag, and nothing changed.
  const auto bad =
      runAtlas({"levels", "set", "--db", db, "--max-errors-m", "0.5,0.1"}, kCliTimeout);
  CHECK(exitCode(bad) == 2);
  CHECK_THAT(bad.output, Catch::Contains("--max-errors-m"));
  CHECK(exitCode(runAtlas({"levels", "set", "--db", db, "--none"}, kCliTimeout)) == 0);
  CHECK_THAT(runAtlas({"levels", "show", "--db", db}, kCliTimeout).output,
             Catch::Contains("level_max_errors_m: none"));
  CHECK(exitCode(runAtlas({"levels", "set", "--db", db, "--max-errors-m", "0.1"}, kCliTimeout)) ==
        0);
  CHECK(ta::storage::Atlas::open(db).value()->levelMaxErrors().value() == std::vector<double>{0.1});
}

TEST_CASE("atlas profile sets, edits, shows and lists rover profiles, refusing bad limits") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  const auto shown = runAtlas({"profile", "show", "default", "--db", db}, kCliTimeout);
  // No atlas yet: show does not make one.
  CHECK(exitCode(shown) != 0);
  const auto made =
      runAtlas({"profile", "set", "scout", "--db", db, "--max-slope-deg", "12", "--max-step-m",
                "0.25", "--max-roughness-m", "0.1", "--radius-m", "0.4", "--height-m", "1.2"},
               kCliTimeout);
  INFO(made.output);
  REQUIRE(exitCode(made) == 0);
  CHECK_THAT(made.output, Catch::Contains("scout: max_slope_deg 12, max_step_m 0.25") &&
                              Catch::Contains("wheel_m 0.3 (version 1)"));
  // An edit keeps what it does not name.
  const auto edit =
      runAtlas({"profile", "set", "scout", "--db", db, "--max-slope-deg", "15"}, kCliTimeout);
  REQUIRE(exitCode(edit) == 0);
  CHECK_THAT(edit.output, Catch::Contains("max_slope_deg 15, max_step_m 0.25") &&
                              Catch::Contains("radius_m 0.4") && Catch::Contains("(version 2)"));
  const auto list = runAtlas({"profile", "list", "--db", db}, kCliTimeout);
  REQUIRE(exitCode(list) == 0);
  CHECK_THAT(list.output, Catch::StartsWith("default: max_slope_deg 20") &&
                              Catch::Contains("\nscout: max_slope_deg 15"));
  CHECK(runAtlas({"profile", "show", "--db", db}, kCliTimeout).output == list.output);
  const auto missing = runAtlas({"profile", "show", "rover", "--db", db}, kCliTimeout);
  CHECK(exitCode(missing) == 3);
  // A new profile needs its limits; a limit out of range names its flag;
  // neither writes anything.
  const auto partial =
      runAtlas({"profile", "set", "rover", "--db", db, "--max-slope-deg", "15"}, kCliTimeout);
  CHECK(exitCode(partial) == 2);
  CHECK_THAT(partial.output, Catch::Contains("--max-step-m"));
  const auto steep =
      runAtlas({"profile", "set", "scout", "--db", db, "--max-slope-deg", "90"}, kCliTimeout);
  CHECK(exitCode(steep) == 2);
  CHECK_THAT(steep.output, Catch::Contains("--max-slope-deg"));
  const auto small =
      runAtlas({"profile", "set", "scout", "--db", db, "--radius-m", "-1"}, kCliTimeout);
  CHECK(exitCode(small) == 2);
  CHECK_THAT(small.output, Catch::Contains("--radius-m"));
  CHECK(exitCode(runAtlas({"profile", "set", "a/b", "--db", db, "--max-slope-deg", "15"},
                          kCliTimeout)) == 2);
  auto atlas = ta::storage::Atlas::open(db, {.create = false, .read_only = true});
  REQUIRE(atlas.ok());
  CHECK((*atlas)->profile("scout")->version == 2);
  CHECK((*atlas)->profile("scout")->profile.max_slope_deg == 15);
  CHECK((*atlas)->profile("rover").error().code == ta::ErrorCode::kNotFound);
}

TEST_CASE("atlas profile delete deletes a profile, not one absent nor the shipped default") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  // No atlas: delete does not make one.
  CHECK(exitCode(runAtlas({"profile", "delete", "scout", "--db", db}, kCliTimeout)) != 0);
  CHECK_FALSE(std::filesystem::exists(db));
  REQUIRE(exitCode(runAtlas(
              {"profile", "set", "scout", "--db", db, "--max-slope-deg", "12", "--max-step-m",
               "0.25", "--max-roughness-m", "0.1", "--radius-m", "0.4", "--height-m", "1.2"},
              kCliTimeout)) == 0);
  const auto deleted = runAtlas({"profile", "delete", "scout", "--db", db}, kCliTimeout);
  INFO(deleted.output);
  CHECK(exitCode(deleted) == 0);
  CHECK_THAT(deleted.output, Catch::Contains("deleted scout (version 1)"));
  const auto again = runAtlas({"profile", "delete", "scout", "--db", db}, kCliTimeout);
  CHECK(exitCode(again) == 3);
  CHECK_THAT(again.output, Catch::Contains("NAME") && Catch::Contains("no profile named 'scout'"));
  const auto shipped = runAtlas({"profile", "delete", "default", "--db", db}, kCliTimeout);
  CHECK(exitCode(shipped) == 1);
  CHECK_THAT(shipped.output, Catch::Contains("'default' ships with the atlas"));
  CHECK(exitCode(runAtlas({"profile", "delete", "a/b", "--db", db}, kCliTimeout)) == 2);
  const auto list = runAtlas({"profile", "list", "--db", db}, kCliTimeout);
  REQUIRE(exitCode(list) == 0);
  CHECK_THAT(list.output,
             Catch::StartsWith("default: max_slope_deg 20") && !Catch::Contains("scout"));
}
