#pragma once
// FNV-1a, 64 bit (Fowler–Noll–Vo): a fast, stable hash for cache keys of
// files (databases, observation models, policies). Not cryptographic.
#include <cstdint>
#include <cstdio>
#include <string>
#include <type_traits>

namespace vantage {

class Fnv1a {
 public:
  void Bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 0x100000001b3ULL;
  }
  // The bytes of a value (numbers, or plain structs without padding concerns).
  template <typename T>
  void Pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    Bytes(&v, sizeof v);
  }
  // Length first, then the characters.
  void String(const std::string& s) {
    Pod<std::uint64_t>(s.size());
    Bytes(s.data(), s.size());
  }
  std::uint64_t value() const { return h_; }
  // 16 hex digits.
  std::string Hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace vantage
