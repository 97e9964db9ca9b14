#pragma once
// Little helpers for versioned binary files: POD values, strings and
// contiguous arrays, with a sticky failure flag so a truncated file is a
// clean error rather than garbage.

#include <Eigen/Core>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

namespace vantage {

// Types written byte for byte: trivially copyable ones, and fixed-size Eigen
// matrices (plain arrays of scalars, though not trivially copyable by the trait).
template <typename T>
struct BinarySafe : std::is_trivially_copyable<T> {};
template <typename S, int R, int C, int O, int MR, int MC>
struct BinarySafe<Eigen::Matrix<S, R, C, O, MR, MC>> : std::bool_constant<(R > 0 && C > 0)> {};

class BinaryWriter {
 public:
  explicit BinaryWriter(std::ostream& out) : out_(out) {}
  template <typename T>
  void Pod(const T& v) {
    static_assert(BinarySafe<T>::value);
    out_.write(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void String(const std::string& s) {
    Pod<std::uint64_t>(s.size());
    out_.write(s.data(), static_cast<std::streamsize>(s.size()));
  }
  template <typename T>
  void Array(const T* data, std::uint64_t n) {
    static_assert(BinarySafe<T>::value);
    Pod<std::uint64_t>(n);
    out_.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(n * sizeof(T)));
  }
  template <typename T>
  void Vector(const std::vector<T>& v) { Array(v.data(), v.size()); }
  bool ok() const { return out_.good(); }

 private:
  std::ostream& out_;
};

class BinaryReader {
 public:
  // Arrays longer than max_elements are refused (a corrupt length field).
  explicit BinaryReader(std::istream& in, std::uint64_t max_elements = 1ULL << 32) : in_(in), max_(max_elements) {}
  template <typename T>
  T Pod() {
    static_assert(BinarySafe<T>::value);
    T v{};
    if (ok_ && !in_.read(reinterpret_cast<char*>(&v), sizeof(T))) ok_ = false;
    return v;
  }
  std::string String() {
    const auto n = Pod<std::uint64_t>();
    if (!ok_ || n > max_) return ok_ = false, std::string();
    std::string s(n, '\0');
    if (!in_.read(s.data(), static_cast<std::streamsize>(n))) ok_ = false;
    return s;
  }
  template <typename T>
  std::vector<T> Vector() {
    const auto n = Pod<std::uint64_t>();
    if (!ok_ || n > max_) return ok_ = false, std::vector<T>();
    std::vector<T> v(n);
    if (n && !in_.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)))) ok_ = false;
    return v;
  }
  bool ok() const { return ok_; }
  void Fail() { ok_ = false; }

 private:
  std::istream& in_;
  std::uint64_t max_;
  bool ok_ = true;
};

}  // namespace vantage
