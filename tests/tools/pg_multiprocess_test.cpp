// The atlas beyond one machine, as separate processes share it: one
// PostgreSQL, two atlasd that mesh nothing and two `atlas worker`, one of
// which is killed mid-scan. What issue 24 promises of them: every scan
// stored once, the same answers from either atlasd, and a killed worker's
// scan finished by the other once its lease ends.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlas_worker_process.hpp"
#include "support/atlasd_process.hpp"
#include "support/child_process.hpp"
#include "support/http_client.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/storage/atlas.hpp"
#include "tools/run_atlas.hpp"

namespace {

using namespace std::chrono_literals;
using ta::test::AtlasWorkerProcess;

// An `atlas push` running beside the test, its output gathered by a thread
// (no Catch2 assertion runs off the test's thread).
class BackgroundPush {
 public:
  explicit BackgroundPush(const std::vector<std::string>& args)
      : child_(TA_ATLAS_PATH, args, {ta::test::ChildStderr::kWithStdout, ""}), reader_([this] {
          char buf[4096];
          std::size_t n = 0;
          while ((n = std::fread(buf, 1, sizeof buf, child_.out())) > 0) output_.append(buf, n);
        }) {}
  ~BackgroundPush() {
    if (reader_.joinable()) {
      child_.stop(SIGKILL);
      reader_.join();
    }
  }
  BackgroundPush(const BackgroundPush&) = delete;
  BackgroundPush& operator=(const BackgroundPush&) = delete;

  // Waits for the push to exit (it does once every scan is stored or
  // failed); its exit code, or -1 if it was killed after `timeout`.
  int finish(std::chrono::milliseconds timeout) {
    const int status = child_.stop(0, timeout);  // signal 0: only wait
    reader_.join();
    return status >= 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  // What it printed; read only after finish().
  const std::string& output() const { return output_; }

 private:
  ta::test::ChildProcess child_;
  std::string output_;
  std::thread reader_;
};

}  // namespace

TEST_CASE(
    "two atlasd and two atlas workers on one postgresql:// atlas: a campaign pushed half to each "
    "atlasd is stored once a scan, both atlasd answer the same region queries, and the scan of a "
    "worker killed mid-scan is finished by the other at attempt 2") {
  ta::test::TempDir dir;
  const std::string url = ta::test::sharedPgCluster().createDatabase("multiprocess");
  // Scans large enough that a claimed one is still meshing (a few hundred
  // milliseconds) when the test kills its worker at the claim's log line.
  ta::sim::CampaignParams params;
  params.scan_count = 8;
  params.lidar.target_points = 20000;
  const auto campaign = ta::sim::runCampaign(ta::test::site(), params, dir.path() / "campaign");
  REQUIRE(campaign.ok());
  std::vector<std::string> half[2];
  for (const auto& record : campaign->scans)
    half[record.index % 2].push_back((dir.path() / "campaign" / record.ply_file).string());

  const std::string rover = ta::test::addToken(url, "sim-rover-1", ta::storage::Role::kRover);
  const std::string reader = ta::test::addToken(url, "ground-op", ta::storage::Role::kOperator);
  // Neither atlasd meshes: only the workers do, so the killed worker's scan
  // can go nowhere but to the other worker.
  ta::test::AtlasdProcess first(ta::test::kAtlasd, url, {"--mesh-workers", "0"});
  ta::test::AtlasdProcess second(ta::test::kAtlasd, url, {"--mesh-workers", "0"});
  auto a = std::make_unique<AtlasWorkerProcess>(url);
  auto b = std::make_unique<AtlasWorkerProcess>(url);
  REQUIRE_FALSE(a->waitFor("info worker atlas=").empty());
  REQUIRE_FALSE(b->waitFor("info worker atlas=").empty());

  // Both pushes at once, each to its atlasd, each with an outbox of its own.
  std::vector<std::unique_ptr<BackgroundPush>> pushes;
  const ta::test::AtlasdProcess* servers[2] = {&first, &second};
  for (int i = 0; i < 2; ++i) {
    std::vector<std::string> args = {"push"};
    args.insert(args.end(), half[i].begin(), half[i].end());
    const std::string outbox = (dir.path() / ("outbox_" + std::to_string(i) + ".sqlite")).string();
    for (const std::string& arg :
         {std::string("--url"), "http://127.0.0.1:" + std::to_string(servers[i]->port()),
          std::string("--token"), rover, std::string("--proxy"), std::string(),
          std::string("--outbox"), outbox})
      args.push_back(arg);
    pushes.push_back(std::make_unique<BackgroundPush>(args));
  }

  // The first claim either worker logs: that worker holds a scan it has not
  // stored (the line is written after the claim commits, before meshing).
  std::string line_a, line_b;
  const auto claim_deadline = std::chrono::steady_clock::now() + 120s;
  while (line_a.empty() && line_b.empty() && std::chrono::steady_clock::now() < claim_deadline) {
    line_a = a->waitFor(" claimed scan=", 0ms);
    line_b = b->waitFor(" claimed scan=", 0ms);
    if (line_a.empty() && line_b.empty()) std::this_thread::sleep_for(2ms);
  }
  REQUIRE_FALSE((line_a.empty() && line_b.empty()));
  std::unique_ptr<AtlasWorkerProcess>& victim = line_a.empty() ? b : a;
  std::unique_ptr<AtlasWorkerProcess>& survivor = line_a.empty() ? a : b;
  const int killed = victim->stop(SIGKILL);
  CHECK(WIFSIGNALED(killed));
  const std::vector<std::string> victim_claimed = victim->claimed();
  const std::vector<std::string> victim_stored = victim->stored();
  INFO("killed worker said:\n" << victim->log());
  REQUIRE(victim_claimed.size() == 1);
  const std::string lost = victim_claimed.front();
  CHECK(victim_stored.empty());

  for (auto& push : pushes) {
    const int code = push->finish(120s);
    INFO("atlas push said:\n" << push->output() << "\nsurviving worker said:\n" << survivor->log());
    CHECK(code == 0);
  }

  // The survivor took the lost scan again once its lease ended.
  INFO("surviving worker said:\n" << survivor->log());
  CHECK_FALSE(survivor->waitFor("claimed scan=" + lost + " attempt=2", 0ms).empty());

  {
    auto atlas = ta::storage::Atlas::open(url, {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    // Every scan once: one submap per scan id, and one try each but the lost one's two.
    ta::storage::RegionQuery everything;
    everything.limit = ta::storage::kMaxRegionLimit;
    const auto page = (*atlas)->querySubmaps(everything);
    REQUIRE(page.ok());
    std::map<std::string, int> submaps_of;
    for (const auto& submap : page->submaps) ++submaps_of[submap.scan_id.str()];
    CHECK(page->submaps.size() == campaign->scans.size());
    for (const auto& record : campaign->scans) {
      const std::string id = record.meta.scan_id.str();
      INFO("scan " << id);
      CHECK(submaps_of[id] == 1);
      const auto scan = (*atlas)->scanRecord(record.meta.scan_id);
      REQUIRE(scan.ok());
      CHECK(scan->status == ta::storage::ScanStatus::kDone);
      CHECK(scan->attempts == (id == lost ? 2 : 1));
    }
  }

  // Either atlasd answers a region query with the same bytes: nothing
  // process-local decides an answer.
  ta::test::HttpClient to_first(first.port(), reader), to_second(second.port(), reader);
  for (const char* bbox : {"0,0,60,30", "0,0,30,15", "20,10,45,30", "30,0,60,20"}) {
    const std::string target = std::string("/v1/submaps?bbox=") + bbox;
    const auto one = to_first.request("GET", target);
    const auto other = to_second.request("GET", target);
    INFO(target << "\n" << one.body << "\n" << other.body);
    CHECK(one.status == 200);
    CHECK(other.status == 200);
    CHECK(one.body == other.body);
  }
  CHECK(to_first.request("GET", "/v1/submaps?bbox=0,0,60,30").body.find(lost) != std::string::npos);

  const auto check = ta::test::runAtlas({"check", "--db", url}, 120s);
  INFO(check.output);
  CHECK(check.exit_code == 0);

  const int status = survivor->stop(SIGTERM);
  CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 0));
  CHECK(first.stop() == 0);
  CHECK(second.stop() == 0);
}
