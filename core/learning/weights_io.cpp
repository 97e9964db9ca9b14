#include "core/learning/weights_io.h"

#include <cstdio>
#include <fstream>
#include <vector>

#include "core/common/binary_io.h"
#include "core/common/fnv1a.h"

namespace vantage::learning {
namespace {

constexpr const char* kMagic = "vantage-learning-weights";
constexpr std::uint64_t kMaxWeights = 1ULL << 24;  // refuse absurd lengths from a corrupt file

std::uint64_t Checksum(const double* data, size_t n) {
  Fnv1a h;
  h.Bytes(data, n * sizeof(double));
  return h.value();
}

std::string Hex(std::uint64_t v) {  // 16 hex digits, like Fnv1a::Hex
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

Status SaveWeights(const std::string& path, const Eigen::VectorXd& w, const FeatureSpec& spec) {
  if (static_cast<std::uint64_t>(w.size()) != spec.length)
    return InvalidArgument("save weights: " + std::to_string(w.size()) + " weights for feature length " +
                           std::to_string(spec.length));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return NotFound("save weights: cannot open " + path + " for writing");
  BinaryWriter writer(out);
  writer.String(kMagic);
  writer.Pod(kWeightsFormatVersion);
  writer.Pod(spec.version);
  writer.Pod(spec.length);
  writer.Pod(spec.fingerprint);
  writer.Array(w.data(), static_cast<std::uint64_t>(w.size()));
  writer.Pod(Checksum(w.data(), static_cast<size_t>(w.size())));
  out.flush();
  if (!writer.ok()) return DataLoss("save weights: writing " + path + " failed");
  return Status::Ok();
}

Result<Eigen::VectorXd> LoadWeights(const std::string& path, const FeatureSpec& expected) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("load weights: cannot open " + path);
  BinaryReader reader(in, kMaxWeights);
  const std::string prefix = "load weights: " + path + ": ";
  if (reader.String() != kMagic || !reader.ok()) return DataLoss(prefix + "not a weights file (bad magic)");
  const auto format = reader.Pod<std::uint32_t>();
  if (!reader.ok()) return DataLoss(prefix + "truncated header");
  if (format != kWeightsFormatVersion)
    return DataLoss(prefix + "format version " + std::to_string(format) + ", this build reads version " +
                    std::to_string(kWeightsFormatVersion));
  const auto version = reader.Pod<std::uint32_t>();
  const auto length = reader.Pod<std::uint64_t>();
  const auto fingerprint = reader.Pod<std::uint64_t>();
  if (!reader.ok()) return DataLoss(prefix + "truncated header");
  if (version != expected.version)
    return DataLoss(prefix + "written for feature version " + std::to_string(version) +
                    ", but the features are version " + std::to_string(expected.version) + "; retrain the policy");
  if (length != expected.length)
    return DataLoss(prefix + "has feature length " + std::to_string(length) + ", but the feature options give " +
                    std::to_string(expected.length) + "; retrain or use the options it was trained with");
  if (fingerprint != expected.fingerprint)
    return DataLoss(prefix + "trained with other feature options (fingerprint " + Hex(fingerprint) + ", expected " +
                    Hex(expected.fingerprint) + ")");
  const std::vector<double> values = reader.Vector<double>();
  const auto checksum = reader.Pod<std::uint64_t>();
  if (!reader.ok()) return DataLoss(prefix + "truncated weights");
  if (values.size() != length)
    return DataLoss(prefix + "header says " + std::to_string(length) + " weights, the array holds " +
                    std::to_string(values.size()));
  if (checksum != Checksum(values.data(), values.size())) return DataLoss(prefix + "checksum mismatch (corrupt file)");
  Eigen::VectorXd w(static_cast<Eigen::Index>(values.size()));
  for (size_t i = 0; i < values.size(); ++i) w(static_cast<Eigen::Index>(i)) = values[i];
  return w;
}

}  // namespace vantage::learning
