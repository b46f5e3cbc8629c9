// Cold-cache steps: the last-level cache's size, and a buffer larger than it
// that Evict() reads and writes line by line, so the next step finds none of
// its weights, state or scratch in any cache (and their lines written back).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace sharp::wcet {

// Bytes of the largest cache the OS reports (sysconf, else sysfs cpu0),
// 0 when none does; *source says where it came from.
size_t LastLevelCacheBytes(std::string* source);

class CacheEvictor {
 public:
  // Allocates and touches `bytes` (rounded up to 64). Call before measuring.
  void Init(size_t bytes);
  size_t bytes() const { return bytes_; }
  // Reads and writes one byte of every 64-byte line of the buffer.
  void Evict();

 private:
  std::unique_ptr<uint8_t[]> buffer_;
  size_t bytes_ = 0;
  volatile uint8_t sink_ = 0;
};

}  // namespace sharp::wcet
