// The whole atlas: health, summary and graph edges.

#include "handlers.hpp"
#include "json.hpp"

namespace ta::api {

Result<Response> getHealth(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  return jsonResponse(200, {{"status", "ok"}, {"version", call.info.version}});
}

Result<Response> getAtlas(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto summary, call.atlas.summary());
  TA_ASSIGN_OR_RETURN(const auto site, call.atlas.site());
  Json j = summaryJson(summary);
  if (site) {
    TA_ASSIGN_OR_RETURN(j["site"], siteJson(*site));
  } else {
    j["site"] = nullptr;
  }
  return jsonResponse(200, j);
}

Result<Response> getGraph(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"submap"}));
  // One submap's edges only: the whole graph is unbounded.
  const std::string* text = call.query.find("submap");
  if (text == nullptr)
    return Error::invalid("submap", "required: the submap id whose edges to list");
  TA_ASSIGN_OR_RETURN(const SubmapId id, parseSubmapId(*text, "submap"));
  // An unknown submap is a 404, not an empty list.
  TA_RETURN_IF_ERROR(call.atlas.submap(id));
  TA_ASSIGN_OR_RETURN(const auto edges, call.atlas.graphEdges(id));
  Json list = Json::array();
  for (const auto& e : edges) list.push_back(graphEdgeJson(e));
  return jsonResponse(200, {{"submap", id.value}, {"edges", std::move(list)}});
}

}  // namespace ta::api
