#include "cache_evict.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace sharp::wcet {
namespace {

// "32768K", "8M" or bytes, as sysfs writes cache sizes; 0 if unreadable.
size_t ReadSysfsSize(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return 0;
  char text[64] = {};
  const bool ok = std::fgets(text, sizeof text, f) != nullptr;
  // NOLINTNEXTLINE(cert-err33-c): closing a stream only read: nothing to report
  std::fclose(f);
  if (!ok) return 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text, &end, 10);
  size_t unit = 1;
  if (end != nullptr && (*end == 'K' || *end == 'k')) unit = 1024;
  if (end != nullptr && (*end == 'M' || *end == 'm')) unit = 1024 * 1024;
  return static_cast<size_t>(v) * unit;
}

// The largest unified or data cache of cpu0 in sysfs (index0, index1, ...).
size_t SysfsLargestCache() {
  size_t best = 0;
  for (int i = 0; i < 16; ++i) {
    const std::string dir = "/sys/devices/system/cpu/cpu0/cache/index" + std::to_string(i);
    const size_t bytes = ReadSysfsSize(dir + "/size");
    if (bytes == 0) continue;
    std::FILE* f = std::fopen((dir + "/type").c_str(), "r");
    char type[32] = {};
    if (f != nullptr) {
      if (std::fgets(type, sizeof type, f) == nullptr) type[0] = '\0';
      // NOLINTNEXTLINE(cert-err33-c): closing a stream only read: nothing to report
      std::fclose(f);
    }
    if (std::strncmp(type, "Instruction", 11) != 0 && bytes > best) best = bytes;
  }
  return best;
}

}  // namespace

size_t LastLevelCacheBytes(std::string* source) {
  // sysfs first: the kernel's view of the caches this CPU shares (in a VM
  // the slice it has); glibc's sysconf (x86: CPUID) may report a whole
  // socket's L3 (measured: 384 MiB beside sysfs's 32 MiB on an EPYC VM),
  // and on ARM it often says 0.
  const size_t sysfs = SysfsLargestCache();
  if (sysfs > 0) {
    *source = "sysfs cpu0";
    return sysfs;
  }
  *source = "unknown";
#if defined(_SC_LEVEL3_CACHE_SIZE) && defined(_SC_LEVEL2_CACHE_SIZE)
  const long l3 = sysconf(_SC_LEVEL3_CACHE_SIZE), l2 = sysconf(_SC_LEVEL2_CACHE_SIZE);
  if (l3 > 0 || l2 > 0) *source = l3 > 0 ? "sysconf L3" : "sysconf L2";
  if (l3 > 0) return static_cast<size_t>(l3);
  if (l2 > 0) return static_cast<size_t>(l2);
#endif
  return 0;
}

void CacheEvictor::Init(size_t bytes) {
  bytes_ = (bytes + 63) / 64 * 64;
  buffer_.reset(new uint8_t[bytes_]);
  std::memset(buffer_.get(), 1, bytes_);  // every page mapped now, not in the first Evict
}

void CacheEvictor::Evict() {
  uint8_t* p = buffer_.get();
  uint8_t acc = sink_;
  for (size_t i = 0; i < bytes_; i += 64) {
    acc = static_cast<uint8_t>(acc + p[i]);
    p[i] = static_cast<uint8_t>(p[i] + 1);
  }
  sink_ = acc;  // volatile: the compiler cannot drop the reads
}

}  // namespace sharp::wcet
