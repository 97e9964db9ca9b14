#pragma once
// Weight files for the learned policy: a small versioned binary file (native
// byte order, like every core/ binary file) with
//   magic "vantage-learning-weights", format version (u32),
//   feature version (u32), feature length k (u64), feature-options
//   fingerprint (u64), the k weights (f64 array), FNV-1a of the weight bytes.
// Loading checks the file against the FeatureSpec the caller will compute
// features with: weights for another feature version, length or set of
// options would silently score the wrong features, so each is an error that
// names both sides.

#include <string>

#include <Eigen/Core>

#include "core/common/status.h"
#include "core/learning/features.h"

namespace vantage::learning {

inline constexpr std::uint32_t kWeightsFormatVersion = 1;

// INVALID_ARGUMENT when w.size() != spec.length; NOT_FOUND / DATA_LOSS when
// the file cannot be written.
Status SaveWeights(const std::string& path, const Eigen::VectorXd& w, const FeatureSpec& spec);

// NOT_FOUND: the file does not open. DATA_LOSS: not a weights file, another
// format version, truncated, checksum mismatch, or written for another
// feature version, length or options than `expected`.
Result<Eigen::VectorXd> LoadWeights(const std::string& path, const FeatureSpec& expected);

}  // namespace vantage::learning
