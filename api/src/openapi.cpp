// GET /openapi.json: the API definition, as written in api/openapi.json.

#include "handlers.hpp"

namespace ta::api {

Result<Response> getOpenApi(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  Response r;
  // application/json rather than application/vnd.oai.openapi+json: clients
  // such as GDAL's OAPIF driver accept the API definition only as JSON or as
  // OpenAPI 3.0, and this one is 3.1.
  r.content_type = "application/json";
  r.body = std::string(openApiDocument());
  return r;
}

}  // namespace ta::api
