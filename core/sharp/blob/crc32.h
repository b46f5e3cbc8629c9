// Checksums of the weight blob: CRC-32 of the whole file, FNV-1a 64 of the
// config entries and of the layout signature (docs/blob_format.md).
//
// CRC-32 is zlib's crc32 (IEEE 802.3, reflected, polynomial 0xEDB88320,
// init and final xor 0xFFFFFFFF), computed slicing-by-8 from constant tables
// (8 KiB of read-only data, no heap). Both checksums are incremental.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp::blob {

// zlib semantics: Crc32(0, data, n) is the CRC of data; feeding the result of
// one call into the next continues the CRC over the concatenation:
//   Crc32(Crc32(0, a, na), b, nb) == Crc32(0, a || b, na + nb).
// `data` may be null only when `size` is 0.
uint32_t Crc32(uint32_t crc, const void* data, size_t size);

// The same as a running accumulator.
class Crc32Accumulator {
 public:
  void Update(const void* data, size_t size) { crc_ = Crc32(crc_, data, size); }
  uint32_t value() const { return crc_; }

 private:
  uint32_t crc_ = 0;
};

inline constexpr uint64_t kFnv1a64Offset = 0xCBF29CE484222325ull;
inline constexpr uint64_t kFnv1a64Prime = 0x100000001B3ull;

// FNV-1a 64: Fnv1a64(kFnv1a64Offset, data, n) is the hash of data; chaining
// calls continues the hash over the concatenation.
inline uint64_t Fnv1a64(uint64_t hash, const void* data, size_t size) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= kFnv1a64Prime;
  }
  return hash;
}

// The same as a running accumulator, with helpers for the text of the layout
// signature (so it can be hashed without building a string).
class Fnv1a64Accumulator {
 public:
  void Update(const void* data, size_t size) { hash_ = Fnv1a64(hash_, data, size); }
  void UpdateByte(uint8_t byte) {
    hash_ ^= byte;
    hash_ *= kFnv1a64Prime;
  }
  // The bytes of a NUL-terminated string, without the NUL.
  void UpdateCString(const char* text) {
    for (; *text != '\0'; ++text) UpdateByte(static_cast<uint8_t>(*text));
  }
  // The decimal digits of `value` (no sign, no leading zeros; "0" for 0).
  void UpdateDecimal(uint64_t value);
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = kFnv1a64Offset;
};

}  // namespace sharp::blob
