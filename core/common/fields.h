#pragma once
// One listing of a struct's fields for its file format and its cache key.
//
// An options struct that decides what a cached file holds (the recognition
// database, the observation model, a solved policy) lists its fields once,
// in a function template next to it:
//
//   template <class Io, class S>
//     requires std::same_as<std::remove_const_t<S>, NoiseOptions>
//   void VisitFields(Io& io, S& o) { io(o.kind); io(o.sigma_m); ... }
//
// and that listing is walked by every Io: FieldWriter<BinaryWriter> writes
// the fields to a file, field by field (never a struct's bytes with their
// padding); FieldReader reads them back; FieldWriter<Fnv1a> hashes them into
// the cache key. A field left out of the listing is then left out of both, so
// the key cannot cover less than the file. Fields that do not change a
// result (thread counts) are not listed. Next to each listing a static_assert
// on the struct's size reminds whoever adds a field to list it.
//
// Values: arithmetic types, bool (one byte), enums (as int32), std::string,
// and nested structs with a VisitFields.

#include <concepts>
#include <cstdint>
#include <string>
#include <type_traits>

// After each listing: fails the build when the struct's size changes on the
// platform the sizes were counted on (x86-64 Linux), so that a new field is
// listed (or said not to shape results) before it can be forgotten.
#if defined(__x86_64__) && defined(__linux__)
#define VANTAGE_FIELDS_COUNTED(T, bytes) \
  static_assert(sizeof(T) == (bytes), "a field was added to " #T ": list it in its VisitFields")
#else
#define VANTAGE_FIELDS_COUNTED(T, bytes) static_assert(true)
#endif

namespace vantage {

// Writes (or hashes) fields through Sink::Pod<T>(v) and Sink::String(s).
template <typename Sink>
class FieldWriter {
 public:
  explicit FieldWriter(Sink& sink) : sink_(sink) {}
  template <typename T>
  void operator()(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      sink_.template Pod<std::uint8_t>(v ? 1 : 0);
    } else if constexpr (std::is_enum_v<T>) {
      sink_.template Pod<std::int32_t>(static_cast<std::int32_t>(v));
    } else if constexpr (std::is_arithmetic_v<T>) {
      sink_.Pod(v);
    } else if constexpr (std::is_same_v<T, std::string>) {
      sink_.String(v);
    } else {
      VisitFields(*this, v);
    }
  }

 private:
  Sink& sink_;
};

// Reads fields through Source::Pod<T>() and Source::String(); the source
// keeps its own failure flag (BinaryReader).
template <typename Source>
class FieldReader {
 public:
  explicit FieldReader(Source& source) : source_(source) {}
  template <typename T>
  void operator()(T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      v = source_.template Pod<std::uint8_t>() != 0;
    } else if constexpr (std::is_enum_v<T>) {
      v = static_cast<T>(source_.template Pod<std::int32_t>());
    } else if constexpr (std::is_arithmetic_v<T>) {
      v = source_.template Pod<T>();
    } else if constexpr (std::is_same_v<T, std::string>) {
      v = source_.String();
    } else {
      VisitFields(*this, v);
    }
  }

 private:
  Source& source_;
};

template <typename Sink, typename T>
void WriteFields(Sink& sink, const T& value) {
  FieldWriter<Sink> w(sink);
  w(value);
}

template <typename Source, typename T>
void ReadFields(Source& source, T& value) {
  FieldReader<Source> r(source);
  r(value);
}

}  // namespace vantage
