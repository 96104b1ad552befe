// The scan queue as seen from outside: one scan's record.

#include "handlers.hpp"
#include "json.hpp"

namespace ta::api {

Result<Response> getScan(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const ScanId id, ScanId::parse(call.captures.at(0), "scan_id"));
  TA_ASSIGN_OR_RETURN(const auto record, call.atlas.scanRecord(id));
  return jsonResponse(200, scanJson(record));
}

}  // namespace ta::api
