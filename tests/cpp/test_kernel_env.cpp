// sharp::platform::UseKernelSetFromEnvironment, the tools' SHARP_KERNELS seam:
// every accepted name picks its set where the CPU has it (and is refused,
// changing nothing, where it does not); "auto", empty and unset keep the
// active set; an unknown name is refused and changes nothing.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "sharp/ops/kernel_set.h"
#include "sharp_platform/kernel_env.h"

namespace {

using sharp::ops::ActiveKernelSet;
using sharp::ops::KernelSet;

// Restores SHARP_KERNELS and the active set after each test.
class KernelEnvTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* v = std::getenv("SHARP_KERNELS");
    had_value_ = v != nullptr;
    if (had_value_) saved_ = v;
    start_ = ActiveKernelSet();
  }
  void TearDown() override {
    if (had_value_) {
      setenv("SHARP_KERNELS", saved_.c_str(), 1);
    } else {
      unsetenv("SHARP_KERNELS");
    }
    sharp::ops::UseKernelSet(start_);
  }
  static bool UseName(const char* name) {
    setenv("SHARP_KERNELS", name, 1);
    return sharp::platform::UseKernelSetFromEnvironment();
  }

  KernelSet start_ = KernelSet::kPortable;

 private:
  bool had_value_ = false;
  std::string saved_;
};

TEST_F(KernelEnvTest, EveryNamePicksItsSetWhereTheCpuHasIt) {
  const struct {
    const char* name;
    KernelSet set;
  } names[] = {{"sse2", KernelSet::kPortable},       {"generic", KernelSet::kPortable},
               {"avx2", KernelSet::kAvx2Fma},        {"avx2-fma", KernelSet::kAvx2Fma},
               {"avx512", KernelSet::kAvx512Fma},    {"avx512-fma", KernelSet::kAvx512Fma},
               {"neon", KernelSet::kNeonFma},        {"neon-fma", KernelSet::kNeonFma}};
  int picked = 0;
  for (const auto& n : names) {
    SCOPED_TRACE(n.name);
    ASSERT_TRUE(sharp::ops::UseKernelSet(start_));
    const bool supported = sharp::ops::KernelSetSupported(n.set);
    EXPECT_EQ(UseName(n.name), supported);
    EXPECT_EQ(ActiveKernelSet(), supported ? n.set : start_);
    picked += supported ? 1 : 0;
  }
  EXPECT_GE(picked, 2);  // at least the portable set's two names on every target
}

TEST_F(KernelEnvTest, AutoEmptyAndUnsetKeepTheSetAnUnknownNameIsRefused) {
  for (const char* v : {"auto", ""}) {
    SCOPED_TRACE(v);
    EXPECT_TRUE(UseName(v));
    EXPECT_EQ(ActiveKernelSet(), start_);
  }
  unsetenv("SHARP_KERNELS");
  EXPECT_TRUE(sharp::platform::UseKernelSetFromEnvironment());
  EXPECT_EQ(ActiveKernelSet(), start_);
  for (const char* v : {"avx9000", "SSE2", "sse2 "}) {
    SCOPED_TRACE(v);
    EXPECT_FALSE(UseName(v));
    EXPECT_EQ(ActiveKernelSet(), start_);
  }
}

}  // namespace
