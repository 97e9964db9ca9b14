#pragma once
// Reading point-cloud files for `vantage recognize`: PCD (v0.7, DATA ascii or
// binary, float x y z among its fields) and PLY (ascii or
// binary_little_endian, a vertex element with x y z properties). Points are
// in metres, in the camera frame, as written by `vantage render`.

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace vantage::cli {

struct CloudFile {
  std::uint32_t width = 0;   // organised: width x height = points
  std::uint32_t height = 1;  // 1 for an unorganised cloud
  std::vector<float> xyz_m;  // packed x y z per point; NaN marks a missing point
  std::size_t size() const { return xyz_m.size() / 3; }
  bool organised() const { return height > 1; }
};

// NOT_FOUND for a missing file; DATA_LOSS naming the file for a malformed one.
Result<CloudFile> ReadCloudFile(const std::string& path);

}  // namespace vantage::cli
