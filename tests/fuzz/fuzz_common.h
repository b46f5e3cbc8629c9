// Shared pieces of the libFuzzer targets (tests/fuzz/, docs/hardening.md):
// a byte reader that never fails (missing bytes read as 0, so every input
// decodes to something), the fixture blob named by an environment variable,
// and the violation report (printed, then abort(): libFuzzer saves the input).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/model_config.h"
#include "sharp/status.h"

namespace sharp::fuzz {

class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : p_(data), n_(size) {}
  bool empty() const { return n_ == 0; }
  size_t left() const { return n_; }
  uint8_t U8() {
    if (n_ == 0) return 0;
    --n_;
    return *p_++;
  }
  uint16_t U16() { return static_cast<uint16_t>(U8() | (U8() << 8)); }
  uint32_t U32() { return static_cast<uint32_t>(U16()) | (static_cast<uint32_t>(U16()) << 16); }
  uint64_t U64() { return static_cast<uint64_t>(U32()) | (static_cast<uint64_t>(U32()) << 32); }
  float F32Bits() {
    const uint32_t u = U32();
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
  }
  double F64Bits() {
    const uint64_t u = U64();
    double d;
    std::memcpy(&d, &u, sizeof d);
    return d;
  }

 private:
  const uint8_t* p_;
  size_t n_;
};

// A violation of a fuzz target's rule: print and abort (libFuzzer reports a
// deadly signal and writes the input as crash-<sha1>).
[[noreturn]] inline void Violation(const char* what) {
  std::fprintf(stderr, "SHARP FUZZ RULE VIOLATION: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

// A file read whole into 64-byte aligned memory (blobs must be aligned).
struct AlignedFile {
  uint8_t* data = nullptr;
  size_t size = 0;
};

inline AlignedFile ReadAlignedFile(const char* path) {
  AlignedFile f;
  FILE* fp = path != nullptr ? std::fopen(path, "rb") : nullptr;
  if (fp == nullptr) return f;
  std::vector<uint8_t> bytes;
  uint8_t buf[1 << 16];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, fp)) > 0) bytes.insert(bytes.end(), buf, buf + got);
  std::fclose(fp);
  f.size = bytes.size();
  f.data = static_cast<uint8_t*>(std::aligned_alloc(64, (bytes.size() + 63) / 64 * 64 + 64));
  if (f.data != nullptr && !bytes.empty()) std::memcpy(f.data, bytes.data(), bytes.size());
  return f;
}

// The weight blob of $<env_var> loaded for `config`, or exit(2) with a message
// (a setup error, not a finding). The memory is kept for the process.
inline const WeightBlob& LoadBlobFromEnv(const char* env_var, const ModelConfig& config) {
  static WeightBlob blob;
  const char* path = std::getenv(env_var);
  const AlignedFile f = ReadAlignedFile(path);
  if (f.data == nullptr) {
    std::fprintf(stderr, "fuzz setup: set %s to a readable weight blob (got %s)\n", env_var,
                 path != nullptr ? path : "nothing");
    std::exit(2);
  }
  const Status s = LoadWeightBlob(f.data, f.size, config, &blob);
  if (s != Status::kOk) {
    std::fprintf(stderr, "fuzz setup: %s does not load: %s\n", path, StatusName(s));
    std::exit(2);
  }
  return blob;
}

inline bool AllFinite(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

inline bool AllFinite(const float* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace sharp::fuzz
