// Reading and writing NumPy .npy files, for the host tools (not the library).
//
// Format versions 1.0, 2.0 and 3.0; little-endian (or byte-order-free) dtypes
// only, C order only. Supported dtypes: |b1, |u1, |i1, <i4, <i8, <f4, <f8.
// Every failure (missing file, truncated data, unsupported dtype, Fortran
// order, malformed header, wrong rank) is reported as an error string: nothing
// here throws, aborts or reads out of bounds on bad input. This is tool code,
// so it allocates freely.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sharp::tools {

enum class NpyDtype { kBool, kUint8, kInt8, kInt32, kInt64, kFloat32, kFloat64 };

// "|b1", "<f4", ...
const char* NpyDescr(NpyDtype dtype);
size_t NpyItemSize(NpyDtype dtype);

struct NpyArray {
  NpyDtype dtype = NpyDtype::kFloat32;
  std::vector<int64_t> shape;  // empty = scalar
  std::vector<uint8_t> data;   // element bytes, little-endian, C order

  int64_t NumElements() const;  // product of shape (1 for a scalar)
  int rank() const { return static_cast<int>(shape.size()); }
  std::string ShapeString() const;  // "(2, 64, 10, 2)"

  // Element i converted to the requested type (no range checks beyond the index).
  double GetDouble(int64_t i) const;
  int64_t GetInt64(int64_t i) const;
};

// Parses an in-memory .npy image. On failure returns false and sets *error
// (a sentence without the file name); *out is then unspecified.
bool ParseNpy(const uint8_t* bytes, size_t size, NpyArray* out, std::string* error);

// Reads `path`. On failure returns false and sets *error, which names the file.
bool ReadNpy(const std::string& path, NpyArray* out, std::string* error);

// The .npy image of `array` (version 1.0 when the header fits, else 2.0).
// Fails when the data size does not match the shape.
bool SerializeNpy(const NpyArray& array, std::vector<uint8_t>* out, std::string* error);

// Writes `array` to `path` (replacing it).
bool WriteNpy(const std::string& path, const NpyArray& array, std::string* error);

// Convenience: a float32 array of the given shape from contiguous values.
NpyArray MakeFloat32Array(const std::vector<int64_t>& shape, const float* values);

// Element-wise conversions with type checks, for reading model inputs.
//   ToFloat32: from f4 or f8 (the value types of a batch), or from any integer
//              type when allow_integer is true (ids).
//   ToInt64:   from any integer type or bool; from floats only when
//              allow_float is true and every value is integral.
//   ToBool:    from b1 only (masks).
bool ToFloat32(const NpyArray& a, std::vector<float>* out, std::string* error, bool allow_integer = false);
bool ToInt64(const NpyArray& a, std::vector<int64_t>* out, std::string* error, bool allow_float = false);
bool ToBool(const NpyArray& a, std::vector<uint8_t>* out, std::string* error);

// FNV-1a 64 over bytes, chainable (pass the previous result as `hash`).
constexpr uint64_t kFnvOffset = 1469598103934665603ull;
uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash = kFnvOffset);

}  // namespace sharp::tools
