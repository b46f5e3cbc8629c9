// What both blob fuzz targets check on every buffer (docs/hardening.md):
//   * LoadWeightBlob against each model configuration (single-agent and
//     multi-agent, AV2 and the tiny test configuration) returns a status and
//     no sanitizer report; a failed load leaves the WeightBlob empty; a
//     successful one hands out tensors that lie inside the buffer (first and
//     last element read, so ASan sees any pointer past it);
//   * the same bytes one byte off alignment are refused;
//   * InspectWeightBlob, then every config entry and tensor entry it offers;
//   * the loader never writes to the buffer.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "fuzz_common.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/model_config.h"
#include "support/blob_builder.h"

namespace sharp::fuzz {

// The smallest configurations the generated table allows (as tests/cpp/test_blob_loader.cpp).
inline constexpr ModelConfig kTinyConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20, 4, 3, 2, 2, 1, 1, 0, 0.1, 150.0};
inline constexpr ModelConfig kTinyMaConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20,
                                              4,      3, 2, 2,  1, 1, 1, 0.1, 150.0};

inline void CheckLoadedTensors(const WeightBlob& b, const uint8_t* base, size_t size) {
  volatile float sink = 0.0f;
  for (size_t i = 0; i < blob::kTensorCount; ++i) {
    const blob::TensorId id = static_cast<blob::TensorId>(i);
    const float* p = b.tensor(id);
    if (p == nullptr) continue;
    const uint64_t n = b.numel(id);
    const uint8_t* first = reinterpret_cast<const uint8_t*>(p);
    if (n == 0 || first < base || first + n * sizeof(float) > base + size) {
      Violation("LoadWeightBlob: kOk with a tensor outside the buffer");
    }
    sink = sink + p[0] + p[n - 1];
  }
  (void)sink;
}

inline void CheckBlobBuffer(const uint8_t* data, size_t size) {
  if (size == 0) {  // an empty buffer may have no address at all
    WeightBlob b;
    if (LoadWeightBlob(data, size, kAv2ModelConfig, &b) == Status::kOk) Violation("LoadWeightBlob: empty buffer loads");
    return;
  }
  const std::vector<uint8_t> before(data, data + size);
  for (const ModelConfig* cfg : {&kAv2ModelConfig, &kAv2MaModelConfig, &kTinyConfig, &kTinyMaConfig}) {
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
        if (v.config_entry(i, &e) != Status::kOk) Violation("BlobView: config entry of a valid view refused");
        if (std::memchr(e.key, 0, sizeof e.key) == nullptr) Violation("BlobView: config key not terminated");
      }
      for (uint32_t i = 0; i < nt; ++i) {
        BlobTensorEntryInfo e;
        (void)v.tensor_entry(i, &e);
        if (std::memchr(e.name, 0, sizeof e.name) == nullptr) Violation("BlobView: tensor name not terminated");
      }
      BlobConfigEntryInfo e;
      if (v.config_entry(nc, &e) == Status::kOk) Violation("BlobView: config entry past the count");
    }
  }
  if (std::memcmp(before.data(), data, size) != 0) Violation("the loader wrote to the blob");
  {
    // One byte off 64-byte alignment: never kOk.
    testing::AlignedBuffer off(data, size, 1);
    WeightBlob b;
    if (LoadWeightBlob(off.data(), size, kAv2ModelConfig, &b) == Status::kOk ||
        LoadWeightBlob(off.data(), size, kTinyConfig, &b) == Status::kOk) {
      Violation("LoadWeightBlob: a misaligned blob loads");
    }
  }
}

}  // namespace sharp::fuzz
