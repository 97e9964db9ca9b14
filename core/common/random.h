#pragma once
// Seeded randomness. Every random process in Vantage takes a seed; independent
// streams (one per rollout, particle block, scene, ...) are derived from
// (seed, index) so results never depend on thread scheduling.

#include <cstdint>
#include <random>

namespace vantage {

using RandomEngine = std::mt19937_64;

// SplitMix64 finaliser: a well-mixed 64-bit value from (seed, stream index).
inline std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

inline RandomEngine MakeEngine(std::uint64_t seed, std::uint64_t stream = 0) {
  return RandomEngine(DeriveSeed(seed, stream));
}

}  // namespace vantage
