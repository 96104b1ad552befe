// Terrain classes over a region: how many submaps of each class meet it and
// how much ground they cover.

#include <array>
#include <cmath>

#include "handlers.hpp"
#include "json.hpp"

namespace ta::api {
namespace {

// Pages of the region query: a page of records (statistics included) is a
// few MB at 1000, and the total is capped so one request cannot walk a
// whole large atlas; past it the client narrows the box.
constexpr std::size_t kClassificationPage = 1000;
constexpr std::size_t kMaxClassificationSubmaps = 100000;

struct ClassTotal {
  std::size_t submaps = 0;
  double projected_area_m2 = 0;
};

Json totalJson(const ClassTotal& t) {
  return {{"submaps", t.submaps}, {"projected_area_m2", t.projected_area_m2}};
}

}  // namespace

Result<Response> getClassification(const Call& call) {
  TA_ASSIGN_OR_RETURN(storage::RegionQuery query, regionQueryOf(call.query, false));
  if (!query.box) {
    return Error::invalid("bbox", "required: minx,miny,maxx,maxy (W, metres); the whole atlas's class counts "
                                  "are in GET /v1/atlas");
  }
  query.limit = kClassificationPage;
  std::array<ClassTotal, kTerrainClassCount> classes{};
  ClassTotal unclassified;
  std::size_t seen = 0;
  while (true) {
    TA_ASSIGN_OR_RETURN(const auto page, call.atlas.querySubmaps(query));
    for (const auto& s : page.submaps) {
      ClassTotal& t = s.classification ? classes[static_cast<std::size_t>(s.classification->terrain_class)]
                                       : unclassified;
      ++t.submaps;
      t.projected_area_m2 += s.statistics.projected_area_m2;
    }
    seen += page.submaps.size();
    if (!page.next_after) break;
    if (seen >= kMaxClassificationSubmaps) {
      return Error::invalid("bbox", "more than " + std::to_string(kMaxClassificationSubmaps) +
                                        " submaps meet this region; ask for a smaller one");
    }
    query.after = page.next_after;
  }
  Json by_class = Json::object();
  for (int k = 0; k < kTerrainClassCount; ++k) {
    by_class[terrainClassName(static_cast<TerrainClass>(k))] = totalJson(classes[static_cast<std::size_t>(k)]);
  }
  by_class["unclassified"] = totalJson(unclassified);
  Json bbox = {query.box->min_m.x(), query.box->min_m.y(), query.box->max_m.x(), query.box->max_m.y()};
  if (std::isfinite(query.box->min_m.z()) || std::isfinite(query.box->max_m.z())) {
    bbox.push_back(query.box->min_m.z());
    bbox.push_back(query.box->max_m.z());
  }
  Json body;
  body["bbox"] = std::move(bbox);
  body["submaps"] = seen;
  body["classes"] = std::move(by_class);
  body["cells"] = nullptr;
  body["cells_note"] = "the per-cell class map lands with the classification issue";
  return jsonResponse(200, body);
}

}  // namespace ta::api
