#include "sharp_platform/file.h"

#include <cstdio>
#include <cstdlib>

namespace sharp::platform {

// NOLINTNEXTLINE(cppcoreguidelines-no-malloc): the buffer of posix_memalign, owned by AlignedFile
AlignedFile::~AlignedFile() { std::free(data_); }

bool ReadFileAligned(const char* path, AlignedFile* out) {
  if (path == nullptr || out == nullptr) return false;
  std::FILE* f = std::fopen(path, "rb");
  if (f == nullptr) return false;
  bool ok = std::fseek(f, 0, SEEK_END) == 0;
  const long size = ok ? std::ftell(f) : -1;
  ok = ok && size >= 0 && std::fseek(f, 0, SEEK_SET) == 0;
  void* mem = nullptr;
  // At least one 64-byte line so that an empty file still has a valid pointer.
  const size_t capacity = (static_cast<size_t>(size > 0 ? size : 1) + 63) / 64 * 64;
  ok = ok && posix_memalign(&mem, 64, capacity) == 0;
  ok = ok && std::fread(mem, 1, static_cast<size_t>(size), f) == static_cast<size_t>(size);
  // NOLINTNEXTLINE(cert-err33-c): closing a stream only read: nothing to report
  std::fclose(f);
  if (!ok) {
    // NOLINTNEXTLINE(cppcoreguidelines-no-malloc): the buffer of posix_memalign, owned by AlignedFile
    std::free(mem);
    return false;
  }
  // NOLINTNEXTLINE(cppcoreguidelines-no-malloc): the buffer of posix_memalign, owned by AlignedFile
  std::free(out->data_);
  out->data_ = static_cast<uint8_t*>(mem);
  out->size_ = static_cast<size_t>(size);
  return true;
}

}  // namespace sharp::platform
