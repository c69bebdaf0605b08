#pragma once
// The one UTC timestamp of the files the program writes (model files and manifests, dataset
// indexes, captured goals): "2026-12-24T10:35:07Z".
#include <string>

namespace tissueguard {

/// The current UTC time as ISO 8601, to the second.
std::string utc_now_iso8601();

}  // namespace tissueguard
