#pragma once
// The atlas API without a transport: handle() maps a Request to a Response.
// It is safe to call from several threads at once.

#include <string>

#include "ta/api/http.hpp"

namespace ta::api {

struct ServiceInfo {
  std::string version;     // program version, reported by /healthz
  std::string atlas_path;  // the atlas file served
};

class Service {
 public:
  explicit Service(ServiceInfo info);

  // Routes the request. Unknown paths answer 404 and known paths with the
  // wrong method 405 (with Allow), both as problem+json.
  Response handle(const Request& request) const;

 private:
  ServiceInfo info_;
};

}  // namespace ta::api
