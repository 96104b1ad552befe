#pragma once
// A scan push as a client sends it: multipart/form-data with the sidecar as
// "meta" and the points as "points" (api/include/ta/api/service.hpp).

#include <string>
#include <utility>
#include <vector>

#include "ta/core/scan.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/sidecar.hpp"

namespace ta::test {

struct FormPart {
  std::string name;
  std::string content_type;  // empty: no Content-Type header
  std::string body;
  std::string filename;  // empty: no filename parameter
};

inline const std::string kFormBoundary = "ta-test-boundary-7d3f";

inline std::string formBody(const std::vector<FormPart>& parts,
                            const std::string& boundary = kFormBoundary) {
  std::string out;
  for (const auto& p : parts) {
    out += "--" + boundary + "\r\n";
    out += "Content-Disposition: form-data; name=\"" + p.name + "\"";
    if (!p.filename.empty()) out += "; filename=\"" + p.filename + "\"";
    out += "\r\n";
    if (!p.content_type.empty()) out += "Content-Type: " + p.content_type + "\r\n";
    out += "\r\n" + p.body + "\r\n";
  }
  out += "--" + boundary + "--\r\n";
  return out;
}

inline std::string formContentType(const std::string& boundary = kFormBoundary) {
  return "multipart/form-data; boundary=" + boundary;
}

// The two parts of a push of `scan`, points as binary PLY.
inline std::vector<FormPart> scanParts(const Scan& scan) {
  return {{"meta", "application/json", ta::formats::writeSidecar(scan.meta), "scan.json"},
          {"points", "application/octet-stream",
           ta::formats::writePly(scan.cloud, ta::formats::PlyEncoding::kBinaryLittleEndian),
           "scan.ply"}};
}

inline std::string scanPushBody(const Scan& scan) {
  return formBody(scanParts(scan));
}

}  // namespace ta::test
