// Reading whole files into 64-byte-aligned memory, for tools and tests.
//
// This is init-time code on hosts with a filesystem; an ECU places the blob
// in flash instead (codegen/sharp-convert --emit-cpp) and never calls this.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp::platform {

class AlignedFile {
 public:
  AlignedFile() = default;
  ~AlignedFile();
  AlignedFile(const AlignedFile&) = delete;
  AlignedFile& operator=(const AlignedFile&) = delete;

  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  friend bool ReadFileAligned(const char* path, AlignedFile* out);
  uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

// False (and out left empty) when the file cannot be opened or read.
bool ReadFileAligned(const char* path, AlignedFile* out);

}  // namespace sharp::platform
