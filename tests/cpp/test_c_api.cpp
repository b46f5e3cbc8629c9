// The C API's statuses are sharp::Status one for one (the values are
// static_asserted in core/src/c/sharp_c_api.cpp; this catches a C++ status
// without a C name), its engines are the C++ objects docs/c_api.md says, and
// the build fingerprint of a normal build matches.
// The C program itself runs in ctest c_api (tests/c_api/).
#include <gtest/gtest.h>

#include <cctype>
#include <cstring>
#include <memory>
#include <random>
#include <string>

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/packed_weights.h"
#include "sharp/build_fingerprint.h"
#include "sharp/c/sharp.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "support/fixture_blobs.h"

namespace {

// "kBlobCrcMismatch" -> "SHARP_STATUS_BLOB_CRC_MISMATCH".
std::string CName(const std::string& cpp) {
  std::string out = "SHARP_STATUS";
  for (size_t i = 1; i < cpp.size(); ++i) {
    if (std::isupper(static_cast<unsigned char>(cpp[i]))) out += '_';
    out += static_cast<char>(std::toupper(static_cast<unsigned char>(cpp[i])));
  }
  return out;
}

TEST(CApiStatus, EveryStatusHasItsCName) {
  int named = 0;
  for (int32_t v = -1000; v < 100000; ++v) {
    const std::string cpp = sharp::StatusName(static_cast<sharp::Status>(v));
    const std::string c = sharp_status_name(v);
    if (cpp == "kUnknownStatus") {
      EXPECT_EQ(c, "SHARP_STATUS_UNKNOWN") << v;
    } else {
      EXPECT_EQ(c, CName(cpp)) << v;
      ++named;
    }
  }
  EXPECT_EQ(named, 74);  // every code of status.h
  EXPECT_EQ(CName("kBlobCrcMismatch"), "SHARP_STATUS_BLOB_CRC_MISMATCH");
  EXPECT_EQ(SHARP_STATUS_BUILD_CONFIG_MISMATCH, static_cast<int32_t>(sharp::Status::kBuildConfigMismatch));
}

// Sentences of a description: a full stop, then a space and a capital.
int Sentences(const std::string& d) {
  int n = 1;
  for (size_t i = 0; i + 2 < d.size(); ++i) {
    if (d[i] == '.' && d[i + 1] == ' ' && std::isupper(static_cast<unsigned char>(d[i + 2]))) ++n;
  }
  return n;
}

// Every status has its own description (status_table.h) of one or two
// sentences, the same through the C API; a value that is none gets one too.
TEST(CApiStatus, EveryStatusHasADescription) {
  const std::string unknown = sharp::StatusDescription(static_cast<sharp::Status>(-7));
  EXPECT_GT(unknown.size(), 20u);
  int described = 0;
  for (int32_t v = -1000; v < 100000; ++v) {
    const sharp::Status s = static_cast<sharp::Status>(v);
    const std::string d = sharp::StatusDescription(s);
    EXPECT_EQ(d, sharp_status_description(v)) << v;
    if (std::string(sharp::StatusName(s)) == "kUnknownStatus") {
      EXPECT_EQ(d, unknown) << v;
      continue;
    }
    ++described;
    EXPECT_NE(d, unknown) << sharp::StatusName(s);
    EXPECT_GE(d.size(), 30u) << sharp::StatusName(s);
    EXPECT_EQ(d.back(), '.') << sharp::StatusName(s);
    EXPECT_LE(Sentences(d), 2) << sharp::StatusName(s) << ": " << d;
  }
  EXPECT_EQ(described, 74);  // every code of status.h
}

// docs/c_api.md states these sizes (fixed by sharp.h on LP64 targets).
TEST(CApiStructs, SizesInTheDocs) {
  if (sizeof(void*) != 8) GTEST_SKIP() << "figures are for LP64";
  EXPECT_EQ(sizeof(sharp_scene_input), 231968u);
  EXPECT_EQ(sizeof(sharp_world_step_result), 1777048u);
  EXPECT_EQ(sizeof(sharp_ma_step_result), 155408u);
  EXPECT_EQ(sharp_world_engine_alignment() & (sharp_world_engine_alignment() - 1), 0u);
  EXPECT_GE(sharp_world_engine_size(), sizeof(sharp_world_step_result));
  EXPECT_EQ(sharp_world_engine_size(), SHARP_WORLD_ENGINE_SIZE);
  EXPECT_EQ(sharp_ma_engine_size(), SHARP_MA_ENGINE_SIZE);
  EXPECT_EQ(sharp_world_engine_alignment(), SHARP_WORLD_ENGINE_ALIGN);
  EXPECT_EQ(sharp_ma_engine_alignment(), SHARP_MA_ENGINE_ALIGN);
}

// docs/c_api.md: an engine's memory is the C++ engine of the memory table
// (docs/integration.md), a C++ scene and result, and the blob's and
// companion's views; nothing else beside padding to the members' alignment.
TEST(CApiStructs, EngineSizesAreTheirCppObjects) {
  const size_t views = sizeof(sharp::WeightBlob) + sizeof(sharp::PackedWeights);
  const size_t world = sizeof(sharp::engine::WorldEngine<sharp::Av2WorldDefault>) + sizeof(sharp::scene::SceneInput) +
                       sizeof(sharp::engine::WorldStepResult<sharp::Av2WorldDefault, SHARP_WORLD_MAX_TARGETS>) + views;
  const size_t ma = sizeof(sharp::engine::MultiAgentWorldEngine<sharp::Av2MaDefault>) +
                    sizeof(sharp::scene::SceneInput) +
                    sizeof(sharp::engine::MultiAgentStepResult<sharp::Av2MaDefault>) + views;
  const size_t padding = 6 * sharp_world_engine_alignment();  // at most one alignment per member (tag included)
  EXPECT_GE(sharp_world_engine_size(), world);
  EXPECT_LE(sharp_world_engine_size(), world + padding);
  EXPECT_GE(sharp_ma_engine_size(), ma);
  EXPECT_LE(sharp_ma_engine_size(), ma + padding);
  EXPECT_EQ(sharp_world_engine_alignment(), 64u);
  EXPECT_EQ(sharp_ma_engine_alignment(), 64u);
}

TEST(BuildFingerprint, ThisBuildMatchesTheLibrary) {
  EXPECT_EQ(sharp::ThisBuildFingerprint(), sharp::LibraryBuildFingerprint());
  EXPECT_EQ(sharp::CheckBuildFingerprint(), sharp::Status::kOk);
  EXPECT_FALSE(sharp::ContractsMultiplyAdd());  // sharp::sharp passes -ffp-contract=off
  EXPECT_EQ((sharp::LibraryBuildFingerprint() >> 16) & 0xFFu, sharp::kAbiVersion);
}

// The C engines never trust their memory (docs/c_api.md): every failing init
// leaves *engine null, and a step or reset on memory no successful init wrote
// at that address is refused. Here so that the sanitizer stage, which runs
// this binary under ASan, walks the same paths as the C program.
struct CMemory {
  explicit CMemory(size_t n) : bytes(static_cast<unsigned char*>(std::aligned_alloc(64, n))), size(n) {}
  ~CMemory() { std::free(bytes); }
  unsigned char* bytes;
  size_t size;
};

TEST(CApiHandles, UntrustedMemoryIsRefusedAndFailedInitsLeaveNull) {
  const sharp::platform::AlignedFile& blob = sharp::testing::FixtureFile("rt_seed1.bin");
  const sharp::platform::AlignedFile& ma_blob = sharp::testing::FixtureFile("rt_ma_seed4.bin");
  if (blob.size() == 0 || ma_blob.size() == 0) GTEST_SKIP() << "fixture blobs missing";
  CMemory world(SHARP_WORLD_ENGINE_SIZE), other(SHARP_WORLD_ENGINE_SIZE), ma(SHARP_MA_ENGINE_SIZE);
  static sharp_scene_input scene;
  static sharp_world_step_result world_result;
  static sharp_ma_step_result ma_result;
  std::memset(&scene, 0, sizeof scene);
  scene.time_s = 1.0;
  auto* sentinel = reinterpret_cast<sharp_world_engine*>(&scene);
  sharp_world_engine* e = sentinel;
  EXPECT_EQ(sharp_world_engine_init(world.bytes + 8, world.size, blob.data(), blob.size(), nullptr, &e),
            SHARP_STATUS_ENGINE_MEMORY_MISALIGNED);
  EXPECT_EQ(e, nullptr);
  e = sentinel;
  EXPECT_EQ(sharp_world_engine_init(world.bytes, world.size - 64, blob.data(), blob.size(), nullptr, &e),
            SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL);
  EXPECT_EQ(e, nullptr);
  e = sentinel;
  EXPECT_EQ(sharp_world_engine_init(world.bytes, world.size, blob.data(), blob.size() - 1, nullptr, &e),
            SHARP_STATUS_BLOB_TRUNCATED);
  EXPECT_EQ(e, nullptr);
  const auto step = [&](void* h) {
    return sharp_world_engine_step(static_cast<sharp_world_engine*>(h), &scene, &world_result);
  };
  EXPECT_EQ(step(world.bytes), SHARP_STATUS_ENGINE_BAD_HANDLE);  // the failed init's memory
  for (int fill : {0x00, 0xA5}) {
    std::memset(other.bytes, fill, other.size);
    EXPECT_EQ(step(other.bytes), SHARP_STATUS_ENGINE_BAD_HANDLE) << fill;
    EXPECT_EQ(sharp_world_engine_reset(reinterpret_cast<sharp_world_engine*>(other.bytes)),
              SHARP_STATUS_ENGINE_BAD_HANDLE);
  }
  std::mt19937 rng(3);
  for (size_t i = 0; i < other.size; ++i) other.bytes[i] = static_cast<unsigned char>(rng());
  EXPECT_EQ(step(other.bytes), SHARP_STATUS_ENGINE_BAD_HANDLE);
  ASSERT_EQ(sharp_world_engine_init(world.bytes, world.size, blob.data(), blob.size(), nullptr, &e), SHARP_STATUS_OK);
  ASSERT_EQ(static_cast<void*>(e), world.bytes);
  std::memcpy(other.bytes, world.bytes, world.size);
  EXPECT_EQ(step(other.bytes), SHARP_STATUS_ENGINE_BAD_HANDLE);  // a copy is not the engine
  EXPECT_EQ(step(world.bytes + 1), SHARP_STATUS_ENGINE_BAD_HANDLE);
  EXPECT_EQ(world_result.num_targets, 0);
  EXPECT_EQ(sharp_ma_engine_step(reinterpret_cast<sharp_ma_engine*>(e), &scene, &ma_result),
            SHARP_STATUS_ENGINE_BAD_HANDLE);
  sharp_ma_engine* m = nullptr;
  ASSERT_EQ(sharp_ma_engine_init(ma.bytes, ma.size, ma_blob.data(), ma_blob.size(), nullptr, &m), SHARP_STATUS_OK);
  EXPECT_EQ(step(m), SHARP_STATUS_ENGINE_BAD_HANDLE);
  EXPECT_EQ(sharp_world_engine_reset(e), SHARP_STATUS_OK);
  EXPECT_NE(step(e), SHARP_STATUS_ENGINE_BAD_HANDLE);  // the live engine still steps (an empty scene)
}

}  // namespace
