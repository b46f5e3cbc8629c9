// What both blob fuzz targets check on every buffer (docs/hardening.md):
//   * LoadWeightBlob against each model configuration (single-agent and
//     multi-agent, AV2 and the tiny test configuration) returns a status and
//     no sanitizer report; a failed load leaves the WeightBlob empty; a
//     successful one hands out tensors, or in the panel form a GEMM weight's
//     panels (never both), that lie inside the buffer (first and last element
//     read, so ASan sees any pointer past it);
//   * the same bytes one byte off alignment are refused;
//   * InspectWeightBlob, then every config entry and tensor entry it offers;
//   * the loader never writes to the buffer.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <initializer_list>

#include "fuzz_common.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/model_config.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SHARP_FUZZ_ASAN 1
#include <sanitizer/asan_interface.h>
#endif
#endif
#ifndef SHARP_FUZZ_ASAN
#define SHARP_FUZZ_ASAN 0
#endif

namespace sharp::fuzz {

// The smallest configurations the generated table allows (as tests/cpp/test_blob_loader.cpp).
inline constexpr ModelConfig kTinyConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20, 4, 3, 2, 2, 1, 1, 0, 0.1, 150.0};
inline constexpr ModelConfig kTinyMaConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20,
                                              4,      3, 2, 2,  1, 1, 1, 0.1, 150.0};

// A reusable 64-byte aligned buffer (no allocation per input: a fresh 0.7 MB
// allocation per run made the edit target ten times slower). The bytes past
// the held size (and before a misaligned start) are poisoned for ASan, so a
// read past the blob is reported as it would be at the end of an allocation.
class Arena {
 public:
  uint8_t* Hold(const uint8_t* src, size_t n, size_t capacity, size_t misalign = 0) {
    Reserve(capacity + misalign);
    Unpoison(mem_, cap_);
    start_ = mem_ + misalign;
    if (n > 0) std::memcpy(start_, src, n);
    size_ = n;
    Poison(mem_, misalign);
    Poison(start_ + n, cap_ - misalign - n);
    return start_;
  }
  // New bytes (growing) are zero; n <= the capacity given to Hold.
  void SetSize(size_t n) {
    Unpoison(start_, n);
    if (n > size_) std::memset(start_ + size_, 0, n - size_);
    size_ = n;
    Poison(start_ + n, static_cast<size_t>(mem_ + cap_ - start_) - n);
  }
  uint8_t* data() const { return start_; }
  size_t size() const { return size_; }

 private:
  void Reserve(size_t n) {
    if (n <= cap_ && mem_ != nullptr) return;
    if (mem_ != nullptr) {
      Unpoison(mem_, cap_);
      std::free(mem_);
    }
    cap_ = (n + 63) / 64 * 64 + 64;
    mem_ = static_cast<uint8_t*>(std::aligned_alloc(64, cap_));
    if (mem_ == nullptr) std::abort();
  }
  static void Poison(const uint8_t* p, size_t n) {
#if SHARP_FUZZ_ASAN
    ASAN_POISON_MEMORY_REGION(p, n);
#else
    (void)p, (void)n;
#endif
  }
  static void Unpoison(const uint8_t* p, size_t n) {
#if SHARP_FUZZ_ASAN
    ASAN_UNPOISON_MEMORY_REGION(p, n);
#else
    (void)p, (void)n;
#endif
  }
  uint8_t* mem_ = nullptr;
  uint8_t* start_ = nullptr;
  size_t cap_ = 0;
  size_t size_ = 0;
};

// Floats the blob stores for tensor `id`: its elements, or its panels.
inline uint64_t StoredFloats(const WeightBlob& b, blob::TensorId id) {
  if (b.panels(id) == nullptr) return b.numel(id);
  const TensorShape s = b.shape(id);
  const uint64_t rows = (uint64_t{s.dims[0]} + blob::kPanelWidth - 1) / blob::kPanelWidth * blob::kPanelWidth;
  return rows * (s.numel() / s.dims[0]);
}

inline void CheckLoadedTensors(const WeightBlob& b, const uint8_t* base, size_t size) {
  volatile float sink = 0.0f;
  for (size_t i = 0; i < blob::kTensorCount; ++i) {
    const blob::TensorId id = static_cast<blob::TensorId>(i);
    if (b.tensor(id) != nullptr && b.panels(id) != nullptr) Violation("LoadWeightBlob: a tensor both plain and panels");
    const float* p = b.tensor(id) != nullptr ? b.tensor(id) : b.panels(id);
    if (p == nullptr) continue;
    const uint64_t n = StoredFloats(b, id);
    const uint8_t* first = reinterpret_cast<const uint8_t*>(p);
    if (n == 0 || first < base || first + n * sizeof(float) > base + size) {
      Violation("LoadWeightBlob: kOk with a tensor outside the buffer");
    }
    sink = sink + p[0] + p[n - 1];
  }
  (void)sink;
}

// `configs`: the model configurations to load against (each load checks the
// CRC over the whole buffer, so the edit target passes fewer).
inline void CheckBlobBuffer(const uint8_t* data, size_t size, std::initializer_list<const ModelConfig*> configs = {
                                &kAv2ModelConfig, &kAv2MaModelConfig, &kTinyConfig, &kTinyMaConfig}) {
  if (size == 0) {  // an empty buffer may have no address at all
    WeightBlob b;
    if (LoadWeightBlob(data, size, kAv2ModelConfig, &b) == Status::kOk) Violation("LoadWeightBlob: empty buffer loads");
    return;
  }
  static Arena before_arena, off_arena;
  const uint8_t* before = before_arena.Hold(data, size, size);
  for (const ModelConfig* cfg : configs) {
    WeightBlob b;
    const Status s = LoadWeightBlob(data, size, *cfg, &b);
    if (s == Status::kOk) {
      if (!b.loaded()) Violation("LoadWeightBlob: kOk but not loaded");
      CheckLoadedTensors(b, data, size);
    } else if (b.loaded()) {
      Violation("LoadWeightBlob: failed but the WeightBlob is not empty");
    }
  }
  {
    BlobView v;
    const Status s = InspectWeightBlob(data, size, &v);
    if (s == Status::kOk) {
      const uint32_t nc = v.header().config_count, nt = v.header().tensor_count;
      for (uint32_t i = 0; i < nc; ++i) {
        BlobConfigEntryInfo e;
        if (v.ConfigEntry(i, &e) != Status::kOk) Violation("BlobView: config entry of a valid view refused");
        if (std::memchr(e.key, 0, sizeof e.key) == nullptr) Violation("BlobView: config key not terminated");
      }
      for (uint32_t i = 0; i < nt; ++i) {
        BlobTensorEntryInfo e;
        (void)v.TensorEntry(i, &e);
        if (std::memchr(e.name, 0, sizeof e.name) == nullptr) Violation("BlobView: tensor name not terminated");
      }
      BlobConfigEntryInfo e;
      if (v.ConfigEntry(nc, &e) == Status::kOk) Violation("BlobView: config entry past the count");
    }
  }
  if (std::memcmp(before, data, size) != 0) Violation("the loader wrote to the blob");
  {
    // One byte off 64-byte alignment: never kOk.
    const uint8_t* off = off_arena.Hold(data, size, size, 1);
    WeightBlob b;
    if (LoadWeightBlob(off, size, **configs.begin(), &b) == Status::kOk) {
      Violation("LoadWeightBlob: a misaligned blob loads");
    }
  }
}

}  // namespace sharp::fuzz
