// Terrain classes over a region: how many submaps of each class meet it and
// how much ground they cover, and the class map of its ground cells
// (storage's Atlas::classMap: computed on demand from the submaps' meshes,
// their cell measures cached per submap version; docs/BENCHMARKS.md
// "Classification" has the figures behind that choice).

#include <array>
#include <cmath>
#include <optional>

#include "handlers.hpp"
#include "json.hpp"
#include "query.hpp"

namespace ta::api {
namespace {

// Pages of the region query: a page of records (statistics included) is a
// few MB at 1000, and the total is capped so one request cannot walk a
// whole large atlas; past it the client narrows the box.
constexpr std::size_t kClassificationPage = 1000;
constexpr std::size_t kMaxClassificationSubmaps = 100000;
// The class map's bounds: 250k cells (a 1 km square at 2 m) is a response of
// about 10 MB; its submaps are decoded, so fewer of them.
constexpr std::size_t kMaxMapCells = 250000;
constexpr std::size_t kMaxMapSubmaps = 5000;

struct ClassTotal {
  std::size_t submaps = 0;
  double projected_area_m2 = 0;
};

Json totalJson(const ClassTotal& t) {
  return {{"submaps", t.submaps}, {"projected_area_m2", t.projected_area_m2}};
}

// Probabilities to 4 decimals: the grid is the bulk of the answer.
double rounded(double p) {
  return std::round(p * 1e4) / 1e4;
}

Json cellsJson(const storage::ClassMapAnswer& a) {
  const terrain::ClassMap& m = a.map;
  Json classes = Json::array();
  Json probabilities = Json::array();
  for (std::size_t i = 0; i < m.grid.cellCount(); ++i) {
    if (m.classes[i] < 0) {
      classes.push_back(nullptr);
      probabilities.push_back(nullptr);
      continue;
    }
    classes.push_back(static_cast<int>(m.classes[i]));
    const auto& p = m.probability[i];
    probabilities.push_back(Json::array({rounded(p[0]), rounded(p[1]), rounded(p[2])}));
  }
  Json areas = Json::object();
  for (int k = 0; k < kTerrainClassCount; ++k) {
    areas[terrainClassName(static_cast<TerrainClass>(k))] = m.area_m2[static_cast<std::size_t>(k)];
  }
  Json j;
  j["model_version"] = a.model_version;
  j["origin_m"] = Json::array({m.grid.x0_m, m.grid.y0_m});
  j["cell_m"] = m.grid.cell_m;
  j["width"] = m.grid.cols;
  j["height"] = m.grid.rows;
  j["legend"] = Json::array({"flat", "hill", "obstacles"});
  j["classes"] = std::move(classes);
  j["probabilities"] = std::move(probabilities);
  j["observed_cells"] = m.observed_cells;
  j["areas_m2"] = std::move(areas);
  j["submaps"] = a.submaps;
  return j;
}

}  // namespace

Result<Response> getClassification(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly(
      {"bbox", "class", "rover_id", "rover", "from", "to", "cell_m", "cells"}));
  TA_ASSIGN_OR_RETURN(storage::RegionQuery query,
                      regionQueryOf(call.query.without({"cell_m", "cells"}), false));
  bool want_cells = true;
  if (const auto* v = call.query.find("cells")) {
    if (*v != "true" && *v != "false") return Error::invalid("cells", "must be true or false");
    want_cells = *v == "true";
  }
  std::optional<double> cell_m;
  if (const auto* v = call.query.find("cell_m")) {
    TA_ASSIGN_OR_RETURN(cell_m, parseFiniteNumber(*v, "cell_m"));
    if (!(*cell_m >= 0.25 && *cell_m <= 20))
      return Error::invalid("cell_m", "must be within [0.25, 20] m");
  }
  if (!query.box) {
    return Error::invalid(
        "bbox",
        "required: minx,miny,maxx,maxy (W, metres); the whole atlas's class counts "
        "are in GET /v1/atlas");
  }
  query.limit = kClassificationPage;
  std::array<std::size_t, kTerrainClassCount> class_submaps{};
  std::size_t unclassified_submaps = 0;
  std::size_t seen = 0;
  while (true) {
    TA_ASSIGN_OR_RETURN(const auto page, call.atlas.querySubmaps(query));
    for (const auto& s : page.submaps) {
      if (s.classification)
        ++class_submaps[static_cast<std::size_t>(s.classification->terrain_class)];
      else
        ++unclassified_submaps;
    }
    seen += page.submaps.size();
    if (!page.next_after) break;
    if (seen >= kMaxClassificationSubmaps) {
      return Error::invalid("bbox", "more than " + std::to_string(kMaxClassificationSubmaps) +
                                        " submaps meet this region; ask for a smaller one");
    }
    query.after = page.next_after;
  }
  // The areas come from the class map, each cell once by the per-cell rule
  // (terrain/cell_rule.hpp): summing whole submaps counted overlaps twice.
  storage::ClassMapQuery map_query;
  map_query.region = query;
  map_query.region.after.reset();
  map_query.cell_m = cell_m;
  map_query.max_cells = kMaxMapCells;
  map_query.max_submaps = kMaxMapSubmaps;
  TA_ASSIGN_OR_RETURN(const storage::ClassMapAnswer map, call.atlas.classMap(map_query));
  Json by_class = Json::object();
  for (int k = 0; k < kTerrainClassCount; ++k) {
    const auto i = static_cast<std::size_t>(k);
    by_class[terrainClassName(static_cast<TerrainClass>(k))] =
        totalJson({class_submaps[i], map.map.area_m2[i]});
  }
  by_class["unclassified"] = totalJson({unclassified_submaps, map.map.unclassified_m2});
  Json bbox = {query.box->min_m.x(), query.box->min_m.y(), query.box->max_m.x(),
               query.box->max_m.y()};
  if (std::isfinite(query.box->min_m.z()) || std::isfinite(query.box->max_m.z())) {
    bbox.push_back(query.box->min_m.z());
    bbox.push_back(query.box->max_m.z());
  }
  Json body;
  body["bbox"] = std::move(bbox);
  body["submaps"] = seen;
  body["unclassified"] = unclassified_submaps;
  body["classes"] = std::move(by_class);
  body["cells"] = nullptr;
  if (want_cells && map.map.labelled_by_cells) {
    body["cells"] = cellsJson(map);
  } else if (want_cells) {
    // No model able to label cells: the areas above are by each cell's winning submap's class.
    body["cells_note"] =
        map.model_version == 0
            ? "the atlas has no active model (atlas train)"
            : "the active model " + std::to_string(map.model_version) +
                  " has no cell classifier (retrain it with atlas train); the areas count each "
                  "cell under its winning submap's class";
  }
  return jsonResponse(200, body);
}

}  // namespace ta::api
