// The weight blobs of the ctest fixture make_test_blobs ($SHARP_TESTDATA),
// loaded once per process and shared by the engine-level tests.
#pragma once

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/packed_weights.h"
#include "sharp/model_config.h"
#include "sharp_platform/file.h"

namespace sharp::testing {

// rt_seed1.bin (random, seed 1, biased interaction), or null when
// $SHARP_TESTDATA or the file is missing or does not load.
const WeightBlob* BiasedFixtureBlob();
// rt_seed2_unbiased.bin (seed 2, unbiased interaction), or null.
const WeightBlob* UnbiasedFixtureBlob();

// The companion file of a fixture blob (NAME.pack, made by codegen/sharp-pack
// in make_test_blobs), validated against `blob`; null when missing or refused.
const PackedWeights* FixturePack(const char* name, const WeightBlob* blob);
inline const PackedWeights* BiasedFixturePack() { return FixturePack("rt_seed1.pack", BiasedFixtureBlob()); }
inline const PackedWeights* UnbiasedFixturePack() {
  return FixturePack("rt_seed2_unbiased.pack", UnbiasedFixtureBlob());
}

// The single-file panel form of a fixture blob (NAME.single.bin, made by
// codegen/sharp-pack --single-file in make_test_blobs), loaded with `config`;
// null when missing or refused.
const WeightBlob* FixtureSingleFile(const char* name, const ModelConfig& config);
inline const WeightBlob* BiasedFixtureSingleFile() { return FixtureSingleFile("rt_seed1.single.bin", kAv2ModelConfig); }

// The bytes of a fixture file (SHARP_TESTDATA/name), 64-byte aligned; empty if missing.
const platform::AlignedFile& FixtureFile(const char* name);

}  // namespace sharp::testing

// Skips the test when the fixture blob `ptr` is missing.
#define SHARP_REQUIRE_FIXTURE_BLOB(ptr)                                             \
  if ((ptr) == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_seed*.bin not available " \
                                        "(made by the make_test_blobs ctest fixture)"
