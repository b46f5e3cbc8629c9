// Minimal reader of NumPy .npy arrays and of uncompressed .npz archives
// (np.savez, not np.savez_compressed), for tests: no zlib, no zip library.
//
//   std::map<std::string, sharp::testing::NpyArray> z;
//   std::string why;
//   ASSERT_TRUE(sharp::testing::ReadNpz(path, &z, &why)) << why;
//   const float* p = z["lane_ids"].Data<float>();
//
// Supported: .npy format versions 1-3, C order, little-endian dtypes
// <f4 <f8 <i4 <i8 |b1 |u1; zip entries STORED (method 0), with or without
// zip64 extra fields (numpy forces them on every entry).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace sharp::testing {

struct NpyArray {
  std::string descr;           // e.g. "<f4"
  std::vector<int64_t> shape;  // () for a scalar
  std::vector<uint8_t> bytes;  // raw data, C order

  int64_t size() const {
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    return n;
  }
  // Typed view; the caller checks descr.
  template <class T>
  const T* Data() const {
    return reinterpret_cast<const T*>(bytes.data());
  }
};

// Parses one .npy image.
bool ParseNpy(const uint8_t* data, size_t size, NpyArray* out, std::string* error);
// Reads a .npy file.
bool ReadNpy(const std::string& path, NpyArray* out, std::string* error);
// Reads every array of an uncompressed .npz; keys without the ".npy" suffix.
bool ReadNpz(const std::string& path, std::map<std::string, NpyArray>* out, std::string* error);

}  // namespace sharp::testing
