#include "sharp/blob/crc32.h"

namespace sharp::blob {
namespace {

constexpr uint32_t kCrcPolynomial = 0xEDB88320u;

// kTables[0] is the classic byte-at-a-time table; kTables[k][b] is the CRC
// register after byte b followed by k zero bytes (slicing-by-8).
struct CrcTables {
  uint32_t t[8][256];
};

constexpr CrcTables MakeCrcTables() {
  CrcTables tables{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t c = b;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ kCrcPolynomial : (c >> 1);
    tables.t[0][b] = c;
  }
  for (uint32_t b = 0; b < 256; ++b) {
    for (int k = 1; k < 8; ++k) {
      const uint32_t prev = tables.t[k - 1][b];
      tables.t[k][b] = (prev >> 8) ^ tables.t[0][prev & 0xFFu];
    }
  }
  return tables;
}

constexpr CrcTables kCrcTables = MakeCrcTables();
static_assert(kCrcTables.t[0][1] == 0x77073096u, "CRC-32 table");
static_assert(kCrcTables.t[0][255] == 0x2D02EF8Du, "CRC-32 table");

}  // namespace

uint32_t Crc32(uint32_t crc, const void* data, size_t size) {
  const auto& t = kCrcTables.t;
  const uint8_t* p = static_cast<const uint8_t*>(data);
  uint32_t c = ~crc;
  // Byte-wise little-endian assembly: no unaligned loads, no type punning,
  // independent of the host byte order.
  while (size >= 8) {
    const uint32_t lo = c ^ (uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) |
                             (uint32_t{p[3]} << 24));
    const uint32_t hi =
        uint32_t{p[4]} | (uint32_t{p[5]} << 8) | (uint32_t{p[6]} << 16) | (uint32_t{p[7]} << 24);
    c = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
        t[3][hi & 0xFFu] ^ t[2][(hi >> 8) & 0xFFu] ^ t[1][(hi >> 16) & 0xFFu] ^ t[0][hi >> 24];
    p += 8;
    size -= 8;
  }
  while (size > 0) {
    c = t[0][(c ^ *p) & 0xFFu] ^ (c >> 8);
    ++p;
    --size;
  }
  return ~c;
}

void Fnv1a64Accumulator::UpdateDecimal(uint64_t value) {
  char digits[20];  // 2^64 - 1 has 20 digits
  int n = 0;
  do {
    digits[n++] = static_cast<char>('0' + value % 10);
    value /= 10;
  } while (value != 0);
  while (n > 0) UpdateByte(static_cast<uint8_t>(digits[--n]));
}

}  // namespace sharp::blob
