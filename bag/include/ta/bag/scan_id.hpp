#pragma once
// Scan ids of bag clouds: RFC 9562 UUIDv5 (SHA-1, name-based) in our own
// namespace, of the bag's name, the topic and the cloud's stamp, so that
// ingesting the same bag again gives the same ids (and is skipped).

#include <string>

#include "ta/bag/messages.hpp"
#include "ta/core/ids.hpp"

namespace ta::bag {

// The namespace of bag scan ids, fixed forever (changing it re-ids every bag).
inline constexpr const char* kBagScanIdNamespace = "4d1c7a52-9b6e-4f0a-8e3d-2b5a7c9e1f60";

// UUIDv5(namespace, name) for any namespace and name (RFC 9562 section 5.5).
ScanId uuidV5(const ScanId& ns, const std::string& name);

// uuidV5(kBagScanIdNamespace, bag_name + "\n" + topic + "\n" + stamp in ns, decimal).
ScanId bagScanId(const std::string& bag_name, const std::string& topic, Stamp stamp);

}  // namespace ta::bag
