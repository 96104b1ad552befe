// The coarse DEM as a client reads it back: the ESRI ASCII grid that PUT
// /v1/dem takes, so what an admin loaded can be fetched, diffed or opened in
// a GIS, and the web viewer draws its hillshade from it.

#include "handlers.hpp"
#include "ta/formats/esri_grid.hpp"

namespace ta::api {

Result<Response> getDem(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto grid, call.atlas.dem());
  if (!grid)
    return Error::notFound("dem", "the atlas has no DEM; an admin loads one with PUT /v1/dem");
  Response r;
  r.content_type = "text/plain; charset=utf-8";
  r.body = formats::writeEsriAscii(*grid);
  const std::string etag = contentEtag(r.body);
  r.headers.emplace_back("ETag", etag);
  if (noneMatchHits(call.request.header("if-none-match"), etag)) {
    r.status = 304;
    r.body.clear();
  }
  return r;
}

}  // namespace ta::api
