#pragma once
// One exception base for the whole project, with a subtype per area, so that callers
// can catch what they can handle and the command line maps each area to an exit status.
#include <stdexcept>
#include <string>

namespace tissueguard {

/// Base of every error tissueguard throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A configuration, scenario or script file is malformed (names file, line and key path).
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// Bad numeric input to the uncertainty core (too few members, NaN, not a rotation, sizes).
class EnsembleError : public Error {
 public:
  using Error::Error;
};

/// A point cloud cannot be used (too few valid points, non-finite, wrong frame).
class CloudError : public Error {
 public:
  using Error::Error;
};

/// A model file or ensemble directory is missing, corrupt or inconsistent.
class ModelError : public Error {
 public:
  using Error::Error;
};

/// A hardware backend failed (fault, disconnect, timeout).
class HardwareError : public Error {
 public:
  using Error::Error;
};

/// A data file (dataset, episode record, PCD/PLY) is malformed.
class FormatError : public Error {
 public:
  using Error::Error;
};

}  // namespace tissueguard
