#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/meshing/statistics_fields.hpp"

using nlohmann::json;
using ta::test::ApiHarness;

namespace {

const json& document() {
  static const json doc = json::parse(ta::api::openApiDocument());
  return doc;
}

const std::set<std::string> kHttpMethods = {"get",     "put",  "post",  "delete",
                                            "options", "head", "patch", "trace"};

// "/v1/submaps/{id}/mesh" -> "/v1/submaps/{}/mesh", the router's spelling.
std::string tablePattern(const std::string& path) {
  std::string out;
  bool in_name = false;
  for (const char c : path) {
    if (c == '{') {
      in_name = true;
      out += "{}";
    } else if (c == '}') {
      in_name = false;
    } else if (!in_name) {
      out += c;
    }
  }
  return out;
}

std::string upper(std::string s) {
  for (auto& c : s) c = static_cast<char>(c - 'a' + 'A');
  return s;
}

struct Operation {
  std::string path;    // as documented, "/v1/submaps/{id}"
  std::string method;  // upper case
  const json* op = nullptr;
};

// Every operation of the document, keyed by table pattern and method.
std::map<std::pair<std::string, std::string>, Operation> documentedOperations() {
  std::map<std::pair<std::string, std::string>, Operation> out;
  for (const auto& [path, item] : document()["paths"].items()) {
    for (const auto& [key, op] : item.items()) {
      if (kHttpMethods.count(key) == 0) continue;
      const auto inserted = out.emplace(std::pair(tablePattern(path), upper(key)),
                                        Operation{.path = path, .method = upper(key), .op = &op});
      INFO(path << " " << key);
      CHECK(inserted.second);  // two paths that the router cannot tell apart
    }
  }
  return out;
}

void collectRefs(const json& node, std::vector<std::string>& refs) {
  if (node.is_object()) {
    for (const auto& [key, value] : node.items()) {
      if (key == "$ref" && value.is_string()) refs.push_back(value.get<std::string>());
      collectRefs(value, refs);
    }
  } else if (node.is_array()) {
    for (const auto& value : node) collectRefs(value, refs);
  }
}

// A $ref, followed (one level) when the node is one.
const json& deref(const json& node) {
  if (node.is_object() && node.contains("$ref")) {
    return document().at(json::json_pointer(node["$ref"].get<std::string>().substr(1)));
  }
  return node;
}

// Whether `value` conforms to `schema`, in the subset of JSON Schema the
// document uses ($ref, oneOf, const, enum, type, required, properties,
// items, minItems, maxItems). Objects are held closed: a key the schema does
// not list is an error, so a field added to a response but not to the
// document is caught. Mismatches go to `errors`, named by JSON path.
bool conforms(const json& value, const json& schema_in, const std::string& path,
              std::vector<std::string>* errors) {
  const json& schema = deref(schema_in);
  const auto fail = [&](const std::string& why) {
    if (errors != nullptr) errors->push_back(path + ": " + why);
    return false;
  };
  if (schema.contains("oneOf")) {
    for (const auto& alternative : schema["oneOf"]) {
      if (conforms(value, alternative, path, nullptr)) return true;
    }
    return fail("matches no oneOf alternative: " + value.dump().substr(0, 120));
  }
  if (schema.contains("const") && value != schema["const"])
    return fail("is not " + schema["const"].dump());
  const json& options = schema.value("enum", json::array());
  if (schema.contains("enum") &&
      std::find(options.begin(), options.end(), value) == options.end()) {
    return fail(value.dump() + " is not in the enum");
  }
  if (schema.contains("type")) {
    const std::string type = schema["type"].get<std::string>();
    const bool ok =
        (type == "object" && value.is_object()) || (type == "array" && value.is_array()) ||
        (type == "string" && value.is_string()) || (type == "boolean" && value.is_boolean()) ||
        (type == "null" && value.is_null()) || (type == "number" && value.is_number()) ||
        (type == "integer" && value.is_number_integer());
    if (!ok) return fail("is not of type " + type + ": " + value.dump().substr(0, 80));
  }
  bool ok = true;
  if (value.is_object()) {
    for (const auto& key : schema.value("required", json::array())) {
      if (!value.contains(key.get<std::string>()))
        ok = fail("lacks required " + key.get<std::string>());
    }
    if (schema.contains("properties")) {
      for (const auto& [key, v] : value.items()) {
        if (!schema["properties"].contains(key)) {
          ok = fail("has " + key + ", which the document does not list");
        } else {
          ok = conforms(v, schema["properties"][key], path + "." + key, errors) && ok;
        }
      }
    }
  }
  if (value.is_array()) {
    if (schema.contains("minItems") && value.size() < schema["minItems"].get<std::size_t>())
      ok = fail("too few items");
    if (schema.contains("maxItems") && value.size() > schema["maxItems"].get<std::size_t>()) {
      ok = fail("too many items");
    }
    if (schema.contains("items")) {
      for (std::size_t i = 0; i < value.size(); ++i) {
        ok =
            conforms(value[i], schema["items"], path + "[" + std::to_string(i) + "]", errors) && ok;
      }
    }
  }
  return ok;
}

// The schema of an operation's response with `status` in `media`.
const json& responseSchema(const std::string& path, const std::string& method,
                           const std::string& status, const std::string& media) {
  const json& response = deref(document()["paths"][path][method]["responses"][status]);
  return response["content"][media]["schema"];
}

}  // namespace

TEST_CASE("the OpenAPI document parses and declares OpenAPI 3.1") {
  const auto& doc = document();
  REQUIRE(doc.is_object());
  REQUIRE(doc["openapi"].is_string());
  CHECK(doc["openapi"].get<std::string>().rfind("3.1.", 0) == 0);
  CHECK(doc["info"]["title"] == "terrain-atlas");
  CHECK(doc["info"]["version"].is_string());
  CHECK(doc["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer");
}

TEST_CASE("GET /openapi.json serves the embedded document as it is written") {
  const ApiHarness api;
  const auto r = api.get("/openapi.json");
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "application/json");
  CHECK(r.body == ta::api::openApiDocument());
  CHECK(api.call("HEAD", "/openapi.json").status == 200);
}

TEST_CASE("every route of the router's table is documented with its method and who may call it") {
  const auto documented = documentedOperations();
  const auto table = ta::api::routeTable();
  REQUIRE_FALSE(table.empty());
  CHECK(std::count_if(table.begin(), table.end(), [](const auto& r) {
          return r.pattern == "/openapi.json" && r.method == "GET" && r.access == "public";
        }) == 1);
  for (const auto& route : table) {
    INFO(route.method << " " << route.pattern);
    const auto it = documented.find({route.pattern, route.method});
    REQUIRE(it != documented.end());
    const json& op = *it->second.op;
    CHECK(op["x-access"] == route.access);
    // A route that exists is no longer planned: drop its x-planned mark.
    CHECK_FALSE(op.contains("x-planned"));
    REQUIRE(op["security"].is_array());
    if (route.access == "public") {
      CHECK(op["security"].empty());
    } else {
      CHECK(op["security"][0] == json({{"bearer", json::array()}}));
      // Only reads may go without a token (when the server allows it).
      CHECK(op["security"].size() ==
            (route.access == "read" || route.access == "read-own" ? 2u : 1u));
      CHECK(op["responses"].contains("401"));
    }
  }
}

TEST_CASE("every documented operation exists in the router's table unless it is marked x-planned") {
  std::set<std::pair<std::string, std::string>> table;
  for (const auto& route : ta::api::routeTable()) table.emplace(route.pattern, route.method);
  int planned = 0;
  for (const auto& [key, operation] : documentedOperations()) {
    INFO(operation.method << " " << operation.path);
    if (table.count(key) == 1) continue;
    CHECK(operation.op->value("x-planned", false));
    ++planned;
  }
  // Planned operations are the other branches' routes, reconciled at merge.
  if (planned > 0) WARN(planned << " documented operations are planned, not routed yet");
}

TEST_CASE("every $ref of the OpenAPI document resolves inside it") {
  std::vector<std::string> refs;
  collectRefs(document(), refs);
  REQUIRE(refs.size() > 50);
  for (const auto& ref : refs) {
    INFO(ref);
    REQUIRE(ref.rfind("#/", 0) == 0);
    CHECK(document().contains(json::json_pointer(ref.substr(1))));
  }
}

TEST_CASE(
    "every operation has a unique id, declares its path parameters and answers errors as "
    "problem+json") {
  std::set<std::string> ids;
  for (const auto& [key, operation] : documentedOperations()) {
    INFO(operation.method << " " << operation.path);
    const json& op = *operation.op;
    REQUIRE(op["operationId"].is_string());
    CHECK(ids.insert(op["operationId"].get<std::string>()).second);
    CHECK(op["x-access"].is_string());

    // Each "{name}" of the path is a path parameter, at the path or the operation.
    std::set<std::string> declared;
    const json& item = document()["paths"][operation.path];
    for (const json* list : {&item, &op}) {
      if (!list->contains("parameters")) continue;
      for (const auto& p : (*list)["parameters"]) {
        const json& param = deref(p);
        if (param["in"] == "path") declared.insert(param["name"].get<std::string>());
      }
    }
    std::set<std::string> named;
    for (std::size_t open = operation.path.find('{'); open != std::string::npos;
         open = operation.path.find('{', open + 1)) {
      named.insert(operation.path.substr(open + 1, operation.path.find('}', open) - open - 1));
    }
    CHECK(declared == named);

    REQUIRE(op["responses"].is_object());
    bool success = false;
    for (const auto& [status, response] : op["responses"].items()) {
      INFO(status);
      success = success || status.front() == '2';
      if (status.front() != '4' && status.front() != '5') continue;
      const json& r = deref(response);
      CHECK(r["content"].contains("application/problem+json"));
    }
    CHECK(success);
  }
}

TEST_CASE("real responses have the shapes the document gives them, key for key") {
  ApiHarness api;
  const auto a = ta::test::addSquare(*api.atlas, 1, ta::test::poseAt(0, 0));
  // b with both directions of the bound, a one-way only (surface_error_m null).
  const auto b = ta::test::addProvenSquare(*api.atlas, 2, ta::test::poseAt(1, 0), 0.004);
  ta::storage::SubmapClass c;
  c.probability = {0.6, 0.3, 0.1};
  REQUIRE(api.atlas->setSubmapClass(a.id, c).ok());
  ta::DemGrid g;
  g.ncols = 2;
  g.nrows = 2;
  g.heights_m.assign(4, 1.f);
  REQUIRE(api.atlas->importDem(g, "test.asc").ok());
  ta::storage::GraphEdge e;
  e.from = a.id;
  e.to = b.id;
  e.T_from_to = ta::test::poseAt(1, 0, 0);
  e.T_from_to.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  e.source = "icp";
  REQUIRE(api.atlas->addGraphEdge(e).ok());
  const std::string a_id = std::to_string(a.id.value);
  const std::string b_id = std::to_string(b.id.value);

  struct Case {
    std::string method, target, path, status, media;
    std::string body = {};
  };
  const Case cases[] = {
      {.method = "GET",
       .target = "/healthz",
       .path = "/healthz",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/atlas",
       .path = "/v1/atlas",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/submaps",
       .path = "/v1/submaps",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/submaps?limit=1",
       .path = "/v1/submaps",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/submaps/" + a_id,
       .path = "/v1/submaps/{id}",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/submaps/" + b_id,
       .path = "/v1/submaps/{id}",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/scans/" + a.scan_id.str(),
       .path = "/v1/scans/{scan_id}",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/elevation?x=2.5&y=0",
       .path = "/v1/elevation",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/elevation?x=900&y=0",
       .path = "/v1/elevation",
       .status = "200",
       .media = "application/json"},
      {.method = "POST",
       .target = "/v1/elevation",
       .path = "/v1/elevation",
       .status = "200",
       .media = "application/json",
       .body = R"({"points": [[2.5, 0], [0.5, 0.5], [900, 0]]})"},
      {.method = "GET",
       .target = "/v1/graph?submap=" + a_id,
       .path = "/v1/graph",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/ogc",
       .path = "/v1/ogc",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/ogc/conformance",
       .path = "/v1/ogc/conformance",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/ogc/collections",
       .path = "/v1/ogc/collections",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/ogc/collections/submaps",
       .path = "/v1/ogc/collections/{collectionId}",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/ogc/collections/submaps/items?limit=1",
       .path = "/v1/ogc/collections/{collectionId}/items",
       .status = "200",
       .media = "application/geo+json"},
      {.method = "GET",
       .target = "/v1/ogc/collections/submaps/items/" + a_id,
       .path = "/v1/ogc/collections/{collectionId}/items/{featureId}",
       .status = "200",
       .media = "application/geo+json"},
      {.method = "GET",
       .target = "/v1/ogc/collections/submaps/items/" + b_id,
       .path = "/v1/ogc/collections/{collectionId}/items/{featureId}",
       .status = "200",
       .media = "application/geo+json"},
      {.method = "GET",
       .target = "/v1/costmap?bbox=0,-1,4,1&cell_m=0.5",
       .path = "/v1/costmap",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/route?from=2.45,-0.05&to=2.55,0.05",
       .path = "/v1/route",
       .status = "200",
       .media = "application/json"},
      {.method = "GET",
       .target = "/v1/route?from=2.45,-0.05&to=900,0",
       .path = "/v1/route",
       .status = "422",
       .media = "application/problem+json"},
      {.method = "POST",
       .target = "/v1/route/check",
       .path = "/v1/route/check",
       .status = "200",
       .media = "application/json",
       .body = R"({"polyline": [[2.45, -0.05], [2.55, 0.05], [5, 0]], "half_width_m": 0.1})"},
      {.method = "GET",
       .target = "/v1/submaps?bbox=1,0,0,1",
       .path = "/v1/submaps",
       .status = "400",
       .media = "application/problem+json"},
      {.method = "GET",
       .target = "/v1/submaps/99",
       .path = "/v1/submaps/{id}",
       .status = "404",
       .media = "application/problem+json"},
  };
  for (const auto& k : cases) {
    INFO(k.method << " " << k.target);
    const auto r = api.call(k.method, k.target, {{"content-type", "application/json"}}, k.body);
    REQUIRE(std::to_string(r.status) == k.status);
    CHECK(r.content_type == k.media);
    std::string method = k.method;
    for (auto& ch : method) ch = static_cast<char>(ch - 'A' + 'a');
    const json& schema = responseSchema(k.path, method, k.status, k.media);
    REQUIRE_FALSE(schema.is_null());
    std::vector<std::string> errors;
    const bool ok = conforms(json::parse(r.body), schema, "$", &errors);
    for (const auto& error : errors) UNSCOPED_INFO(error);
    CHECK(ok);
  }
}

TEST_CASE(
    "every field of the statistics table is a required number of the Statistics schema, with its "
    "description and unit") {
  const json& schema = document()["components"]["schemas"]["Statistics"];
  const json& required = schema["required"];
  const json& ogc = document()["components"]["schemas"]["OgcFeature"]["properties"]["properties"];
  for (const ta::meshing::StatisticField& f : ta::meshing::kStatisticFields) {
    const std::string name(f.name);
    INFO(name);
    REQUIRE(schema["properties"].contains(name));
    const json& property = schema["properties"][name];
    CHECK(property["type"] == "number");
    CHECK(std::find(required.begin(), required.end(), name) != required.end());
    // Said here, not by a pointer to a document users do not have: the
    // table's line first (capitalised), then whatever the API adds.
    REQUIRE(property.contains("description"));
    std::string line(f.description);
    line[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(line[0])));
    CHECK(property["description"].get<std::string>().rfind(line, 0) == 0);
    CHECK(property["x-unit"] == std::string(f.unit));
    // The OGC features' copies say the same.
    if (ogc["properties"].contains(name)) CHECK(ogc["properties"][name] == property);
  }
  CHECK(schema["description"].get<std::string>().find("DESIGN") == std::string::npos);
  for (const char* histogram : {"slope_histogram", "slope_histogram_full"})
    CHECK(schema["properties"][histogram].contains("description"));
  for (const auto& [name, property] :
       document()["components"]["schemas"]["SlopeHistogram"]["properties"].items()) {
    INFO(name);
    CHECK(property.contains("description"));
  }
}

TEST_CASE(
    "every routed operation takes exactly the query parameters the document gives it, by name") {
  ta::test::AdminHarness api;
  for (const auto& [key, operation] : documentedOperations()) {
    if (operation.op->value("x-planned", false)) continue;
    // The viewer's files answer whatever the query (a cache-busting ?v=1).
    if (operation.path == "/" || operation.path == "/assets/{file}") continue;
    INFO(operation.method << " " << operation.path);
    std::set<std::string> documented;
    const json& item = document()["paths"][operation.path];
    for (const json* list : {&item, operation.op}) {
      if (!list->contains("parameters")) continue;
      for (const auto& p : (*list)["parameters"]) {
        const json& param = deref(p);
        if (param["in"] == "query") documented.insert(param["name"].get<std::string>());
      }
    }
    // An unknown parameter is refused before anything else, with the list of
    // the ones the route takes (QueryParams::allowOnly).
    // Path parameters: the one OGC collection, else submap, edge or feature 1.
    std::string target = operation.path;
    for (auto at = target.find('{'); at != std::string::npos; at = target.find('{')) {
      const auto end = target.find('}', at);
      const std::string value =
          target.substr(at, end - at + 1) == "{collectionId}" ? "submaps" : "1";
      target.replace(at, end - at + 1, value);
    }
    const auto r = api.call(operation.method, target + "?zz_unknown=1");
    INFO(r.status << " " << r.body);
    REQUIRE(r.status == 400);
    const auto problem = json::parse(r.body);
    CHECK(problem.value("field", std::string()) == "zz_unknown");
    const std::string detail = problem.value("detail", std::string());
    const std::string lead = "this route takes: ";
    const auto from = detail.find(lead);
    REQUIRE(from != std::string::npos);
    std::set<std::string> routed;
    const std::string list =
        detail.substr(from + lead.size(), detail.rfind(')') - from - lead.size());
    if (list != "none") {
      for (std::size_t start = 0;;) {
        const auto comma = list.find(", ", start);
        routed.insert(list.substr(start, comma - start));
        if (comma == std::string::npos) break;
        start = comma + 2;
      }
    }
    CHECK(routed == documented);
  }
}
