// A live atlasd answers every bad request with the right 4xx and a
// problem+json body naming the problem, and the atlas is unchanged after.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/http_client.hpp"
#include "support/scan_push.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"

using nlohmann::json;
using Headers = std::vector<std::pair<std::string, std::string>>;

namespace {

using ta::test::kAtlasd;

struct BadRequest {
  const char* what;
  std::string method, target;
  std::string body;
  Headers headers;
  int status;
  std::string field;  // the "field" of the problem, when it names one
};

}  // namespace

TEST_CASE("a table of bad requests is answered with the right 4xx problem and changes nothing") {
  ta::test::TempDir dir;
  const std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                               ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string(),
                                 {"--body-limit-bytes", "8000000", "--uri-limit-bytes", "2048"});
  const std::string operator_token =
      ta::test::addToken((dir.path() / "atlas.db").string(), "ops", ta::storage::Role::kOperator);
  ta::test::HttpClient setup(server.port(), admin);
  const auto scan = ta::test::simScan(500, 10, 6, 0, 4000);
  const Headers form = {{"Content-Type", ta::test::formContentType()}};
  const std::string scan_path = "/v1/scans/" + scan.meta.scan_id.str();
  REQUIRE(setup.request("PUT", scan_path, ta::test::scanPushBody(scan), form).status == 202);
  const auto record = json::parse(setup.request("GET", scan_path + "?wait_ms=60000").body);
  REQUIRE(record["status"] == "done");
  const std::string submap =
      "/v1/submaps/" + std::to_string(record["submap_id"].get<std::int64_t>());
  const std::string before = setup.request("GET", "/v1/atlas").body;
  const std::string before_submap = setup.request("GET", submap).body;
  const std::string stale =
      "\"" + std::to_string(record["submap_id"].get<std::int64_t>()) + "-999\"";
  const std::string pose = R"({"t": [1, 2, 0.5], "q": [1, 0, 0, 0]})";
  const Headers as_operator = {{"Authorization", "Bearer " + operator_token}};
  const Headers no_token = {{"Authorization", ""}};

  const Headers json_type = {{"Content-Type", "application/json"}};
  auto parts = ta::test::scanParts(scan);
  auto pushWith = [&](std::size_t i, ta::test::FormPart p) {
    auto copy = parts;
    copy[i] = std::move(p);
    return ta::test::formBody(copy);
  };
  auto metaWith = [&](const std::string& from, const std::string& to) {
    std::string meta = parts[0].body;
    const auto at = meta.find(from);
    REQUIRE(at != std::string::npos);
    return pushWith(0, {"meta", "application/json", meta.replace(at, from.size(), to), ""});
  };
  ta::Scan changed = scan;
  changed.cloud.points_s.pop_back();
  const std::string other_id = "/v1/scans/a7000000-0000-4000-8000-0000000000ff";

  const std::vector<BadRequest> cases = {
      {"bbox of three numbers", "GET", "/v1/submaps?bbox=1,2,3", "", {}, 400, "bbox"},
      {"inverted bbox", "GET", "/v1/submaps?bbox=3,0,1,1", "", {}, 400, "bbox"},
      {"non-finite bbox", "GET", "/v1/submaps?bbox=nan,0,1,1", "", {}, 400, "bbox"},
      {"bbox that is not numbers", "GET", "/v1/submaps?bbox=a,b,c,d", "", {}, 400, "bbox"},
      {"limit zero", "GET", "/v1/submaps?limit=0", "", {}, 400, "limit"},
      {"limit too large", "GET", "/v1/submaps?limit=10001", "", {}, 400, "limit"},
      {"cursor not a cursor", "GET", "/v1/submaps?cursor=abc", "", {}, 400, "cursor"},
      {"unknown class", "GET", "/v1/submaps?class=swamp", "", {}, 400, "class"},
      {"bad time", "GET", "/v1/submaps?from=yesterday", "", {}, 400, "from"},
      {"unknown parameter", "GET", "/v1/submaps?colour=red", "", {}, 400, "colour"},
      {"repeated parameter", "GET", "/v1/submaps?limit=1&limit=2", "", {}, 400, "limit"},
      {"bad percent escape", "GET", "/v1/submaps?rover=%zz", "", {}, 400, "rover"},
      {"submap id not a number", "GET", "/v1/submaps/abc", "", {}, 400, "id"},
      {"unknown submap", "GET", "/v1/submaps/999999", "", {}, 404, ""},
      {"unknown mesh format", "GET", submap + "/mesh?format=stl", "", {}, 400, "format"},
      {"unknown frame", "GET", submap + "/mesh?frame=moon", "", {}, 400, "frame"},
      {"scan id not a UUID", "GET", "/v1/scans/not-a-uuid", "", {}, 400, "scan_id"},
      {"unknown scan", "GET", other_id, "", {}, 404, ""},
      {"negative wait", "GET", scan_path + "?wait_ms=-1", "", {}, 400, "wait_ms"},
      {"elevation without y", "GET", "/v1/elevation?x=1", "", {}, 400, "y"},
      {"infinite elevation x", "GET", "/v1/elevation?x=inf&y=1", "", {}, 400, "x"},
      {"elevation batch not JSON", "POST", "/v1/elevation", "{\"points\": [", json_type, 400, ""},
      {"elevation batch too deep", "POST", "/v1/elevation",
       std::string(100, '[') + std::string(100, ']'), json_type, 400, ""},
      {"elevation batch as text",
       "POST",
       "/v1/elevation",
       "{\"points\": []}",
       {{"Content-Type", "text/plain"}},
       415,
       ""},
      {"elevation point of one number", "POST", "/v1/elevation", "{\"points\": [[1]]}", json_type,
       400, "points"},
      {"graph of a non-number", "GET", "/v1/graph?submap=x", "", {}, 400, "submap"},
      {"push that is not multipart", "PUT", scan_path, "{}", json_type, 415, "Content-Type"},
      {"push truncated", "PUT", scan_path, ta::test::scanPushBody(scan).substr(0, 300), form, 400,
       "body"},
      {"push of Draco", "PUT", scan_path,
       pushWith(1, {"points", "application/x-draco", "DRACO\x02\x02", ""}), form, 415, "points"},
      {"push whose meta names another scan", "PUT", other_id, ta::test::scanPushBody(scan), form,
       400, "meta.scan_id"},
      {"push with a non-unit quaternion", "PUT", scan_path, metaWith("\"q\": [", "\"q\": [3, "),
       form, 400, "meta.pose"},
      {"push with a bad rover id", "PUT", scan_path,
       metaWith("\"rover_id\": \"", "\"rover_id\": \"a b/"), form, 400, "meta.rover_id"},
      {"push of other points under a known id", "PUT", scan_path, ta::test::scanPushBody(changed),
       form, 409, "scan_id"},
      {"pose edit without If-Match", "PATCH", submap + "/pose", pose, json_type, 428, "if-match"},
      {"pose edit on a stale version",
       "PATCH",
       submap + "/pose",
       pose,
       {{"Content-Type", "application/json"}, {"If-Match", stale}},
       412,
       "if-match"},
      {"delete of a stale version", "DELETE", submap, "", {{"If-Match", stale}}, 412, "if-match"},
      {"DEM that is not a grid",
       "PUT",
       "/v1/dem",
       "ncols 2\nnrows x\n",
       {{"Content-Type", "text/plain"}},
       400,
       ""},
      {"edge to an unknown submap", "POST", "/v1/graph",
       R"({"from": 999, "to": 998, "T_from_to": {"t": [0, 0, 0], "q": [1, 0, 0, 0]}, "source": "test"})",
       json_type, 400, "from"},
      {"pose edit as an operator", "PATCH", submap + "/pose", pose, as_operator, 403,
       "authorization"},
      {"delete as an operator", "DELETE", submap, "", as_operator, 403, "authorization"},
      {"DEM upload as an operator", "PUT", "/v1/dem", "", as_operator, 403, "authorization"},
      {"edge as an operator", "POST", "/v1/graph", "{}", as_operator, 403, "authorization"},
      {"edge delete as an operator", "DELETE", "/v1/graph/1", "", as_operator, 403,
       "authorization"},
      {"push as an operator", "PUT", scan_path, ta::test::scanPushBody(scan), as_operator, 403,
       "authorization"},
      {"pose edit without a token", "PATCH", submap + "/pose", pose, no_token, 401,
       "authorization"},
      {"delete without a token", "DELETE", submap, "", no_token, 401, "authorization"},
      {"DEM upload without a token", "PUT", "/v1/dem", "", no_token, 401, "authorization"},
      {"edge without a token", "POST", "/v1/graph", "{}", no_token, 401, "authorization"},
      {"edge delete without a token", "DELETE", "/v1/graph/1", "", no_token, 401, "authorization"},
      {"push without a token", "PUT", scan_path, "", no_token, 401, "authorization"},
      {"read with an unknown token",
       "GET",
       "/v1/atlas",
       "",
       {{"Authorization", "Bearer ta_" + std::string(43, 'A')}},
       401,
       "authorization"},
      {"token in the query string", "GET", "/v1/atlas?access_token=abc", "", {}, 400, ""},
      {"wrong method", "DELETE", "/v1/atlas", "", {}, 405, ""},
      {"unknown path", "GET", "/v2/atlas", "", {}, 404, ""},
      {"URI too long", "GET", "/v1/submaps?bbox=" + std::string(3000, '1'), "", {}, 414, ""},
      {"header too large",
       "GET",
       "/v1/atlas",
       "",
       {{"X-Filler", std::string(20000, 'x')}},
       431,
       ""},
      {"body too large", "PUT", other_id, std::string(8000001, 'x'), form, 413, ""},
  };
  REQUIRE(cases.size() >= 30);
  for (const auto& c : cases) {
    INFO(c.what << ": " << c.method << " " << c.target.substr(0, 80));
    // A fresh connection each: a transport error closes the connection.
    ta::test::HttpClient client(server.port(), admin);
    ta::test::HttpReply r;
    if (c.status == 413) {
      // Only the header: the answer must come before the body is read.
      client.sendRaw(c.method + " " + c.target +
                     " HTTP/1.1\r\nHost: a\r\nContent-Type: " + ta::test::formContentType() +
                     "\r\nContent-Length: " + std::to_string(c.body.size()) + "\r\n\r\n");
      r = client.read();
    } else {
      r = client.request(c.method, c.target, c.body, c.headers);
    }
    INFO(r.body.substr(0, 300));
    CHECK(r.status == c.status);
    REQUIRE(r.content_type == "application/problem+json");
    const auto problem = json::parse(r.body);
    CHECK(problem["status"] == c.status);
    CHECK_FALSE(problem["detail"].get<std::string>().empty());
    if (!c.field.empty()) {
      REQUIRE(problem.contains("field"));
      CHECK_THAT(problem["field"].get<std::string>(), Catch::StartsWith(c.field));
    }
  }
  ta::test::HttpClient after(server.port(), admin);
  CHECK(after.request("GET", "/v1/atlas").body == before);
  CHECK(after.request("GET", submap).body == before_submap);
  CHECK(json::parse(after.request("GET", scan_path).body) == record);
  CHECK(after.request("GET", other_id).status == 404);
}
