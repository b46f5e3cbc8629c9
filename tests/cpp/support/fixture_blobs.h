// The weight blobs of the ctest fixture make_test_blobs ($SHARP_TESTDATA),
// loaded once per process and shared by the engine-level tests.
#pragma once

#include "sharp/blob/blob_loader.h"
#include "sharp/model_config.h"

namespace sharp::testing {

// rt_seed1.bin (random, seed 1, biased interaction), or null when
// $SHARP_TESTDATA or the file is missing or does not load.
const WeightBlob* BiasedFixtureBlob();
// rt_seed2_unbiased.bin (seed 2, unbiased interaction), or null.
const WeightBlob* UnbiasedFixtureBlob();

}  // namespace sharp::testing

// Skips the test when the fixture blob `ptr` is missing.
#define SHARP_REQUIRE_FIXTURE_BLOB(ptr)                                             \
  if ((ptr) == nullptr) GTEST_SKIP() << "SHARP_TESTDATA/rt_seed*.bin not available " \
                                        "(made by the make_test_blobs ctest fixture)"
