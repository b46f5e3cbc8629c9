// libFuzzer target: the C API's engine handles (sharp/c/sharp.h). Each input
// makes memory that no successful init wrote at that address and hands it to
// sharp_world_engine_step / _reset and sharp_ma_engine_step / _reset:
//   0  a fill byte (zeros, 0xA5, any)        2  a copy of the live engine's first bytes
//   1  pseudo-random bytes from a seed       3  the live engine with tag bytes overwritten
//   4  the other engine type's live handle
// at an offset of 0..63 bytes (misaligned handles), then up to 64 input bytes
// over the handle's first bytes, so the fuzzer can build tags byte by byte.
//
// Rule: every such call returns SHARP_STATUS_ENGINE_BAD_HANDLE (a step also
// in result->status, with no rows), and nothing past the 24-byte tag is read:
// under ASan the rest of the scratch memory is poisoned while the call runs.
// The one exception is what the tag cannot tell from an engine: its bytes
// equal to the tag a successful init writes at that address (the live
// engine's own, or a forgery); such inputs are counted, and only the live
// engine's own may step. A violation aborts (libFuzzer saves the input).
//
// Weights: $SHARP_FUZZ_BLOB (rt_seed1.bin) and $SHARP_FUZZ_MA_BLOB
// (rt_ma_seed4.bin) of tests/make_test_blobs.sh, for the live engines.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fuzz_common.h"
#include "sharp/c/sharp.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SHARP_FUZZ_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define SHARP_FUZZ_ASAN 1
#endif
#ifdef SHARP_FUZZ_ASAN
#include <sanitizer/asan_interface.h>
#define POISON(p, n) ASAN_POISON_MEMORY_REGION(p, n)
#define UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION(p, n)
#else
#define POISON(p, n) ((void)(p), (void)(n))
#define UNPOISON(p, n) ((void)(p), (void)(n))
#endif

namespace {

// The tag's layout (sharp_c_api.cpp): magic, configuration fingerprint, address.
constexpr size_t kTagBytes = 16 + sizeof(void*);
constexpr size_t kScratch = (SHARP_WORLD_ENGINE_SIZE > SHARP_MA_ENGINE_SIZE ? SHARP_WORLD_ENGINE_SIZE
                                                                           : SHARP_MA_ENGINE_SIZE) + 64;
constexpr size_t kWindow = 1 << 16;  // bytes of the scratch an input writes

alignas(64) unsigned char g_world[SHARP_WORLD_ENGINE_SIZE];
alignas(64) unsigned char g_ma[SHARP_MA_ENGINE_SIZE];
alignas(64) unsigned char g_scratch[kScratch];
sharp_world_engine* g_live_world = nullptr;
sharp_ma_engine* g_live_ma = nullptr;
unsigned char g_world_tag[16];  // magic and fingerprint the live engines' inits wrote
unsigned char g_ma_tag[16];
sharp_scene_input g_scene;  // empty: a trusted handle's step ends at the scene checks
sharp_world_step_result g_world_result;
sharp_ma_step_result g_ma_result;

struct Counts {
  uint64_t inputs = 0, refused = 0, forged = 0, live = 0;
} g_counts;

void PrintCounts() {
  std::fprintf(stderr, "fuzz_c_handle: %llu inputs, %llu calls refused, %llu forged tags, %llu live steps\n",
               static_cast<unsigned long long>(g_counts.inputs), static_cast<unsigned long long>(g_counts.refused),
               static_cast<unsigned long long>(g_counts.forged), static_cast<unsigned long long>(g_counts.live));
}

// Whether the bytes at `h` are the tag a successful init of the engine type
// (its magic and fingerprint: `kind`) writes at address h.
bool TagOf(const unsigned char* kind, const unsigned char* h) {
  unsigned char want[kTagBytes];
  std::memcpy(want, kind, 16);
  const void* self = h;
  std::memcpy(want + 16, &self, sizeof self);
  return std::memcmp(want, h, kTagBytes) == 0;
}

void CheckRefused(sharp_status s, const char* what) {
  ++g_counts.refused;
  if (s != SHARP_STATUS_ENGINE_BAD_HANDLE) {
    std::fprintf(stderr, "%s returned %s\n", what, sharp_status_name(s));
    sharp::fuzz::Violation("C API: untrusted engine memory not refused with ENGINE_BAD_HANDLE");
  }
}

// Steps and resets `h` as the chosen engine type; `live`: h is that type's
// live engine (its own tag may step).
void Call(unsigned char* h, bool ma, bool live) {
  if (TagOf(ma ? g_ma_tag : g_world_tag, h)) {
    ++g_counts.forged;
    if (!live) return;  // a forgery the tag cannot tell: not a finding
    ++g_counts.live;
    const sharp_status s = ma ? sharp_ma_engine_step(reinterpret_cast<sharp_ma_engine*>(h), &g_scene, &g_ma_result)
                              : sharp_world_engine_step(reinterpret_cast<sharp_world_engine*>(h), &g_scene,
                                                        &g_world_result);
    if (s == SHARP_STATUS_ENGINE_BAD_HANDLE) sharp::fuzz::Violation("C API: the live engine's own tag refused");
    return;
  }
  if (ma) {
    CheckRefused(sharp_ma_engine_step(reinterpret_cast<sharp_ma_engine*>(h), &g_scene, &g_ma_result), "ma step");
    if (g_ma_result.status != SHARP_STATUS_ENGINE_BAD_HANDLE || g_ma_result.num_rows != 0) {
      sharp::fuzz::Violation("C API: a refused MA handle's result is not BAD_HANDLE with no rows");
    }
    CheckRefused(sharp_ma_engine_reset(reinterpret_cast<sharp_ma_engine*>(h)), "ma reset");
  } else {
    CheckRefused(sharp_world_engine_step(reinterpret_cast<sharp_world_engine*>(h), &g_scene, &g_world_result),
                 "world step");
    if (g_world_result.status != SHARP_STATUS_ENGINE_BAD_HANDLE || g_world_result.num_targets != 0) {
      sharp::fuzz::Violation("C API: a refused world handle's result is not BAD_HANDLE with no rows");
    }
    CheckRefused(sharp_world_engine_reset(reinterpret_cast<sharp_world_engine*>(h)), "world reset");
  }
}

// Scratch memory: written, then everything past the tag poisoned for the call.
void ScratchInput(sharp::fuzz::ByteReader& in, int mode, size_t offset, bool ma) {
  unsigned char* h = g_scratch + offset;
  if (mode == 0) {
    std::memset(h, in.U8(), kWindow);
  } else if (mode == 1) {
    uint64_t x = in.U64() | 1;
    for (size_t i = 0; i < kWindow; ++i) {
      x ^= x << 13, x ^= x >> 7, x ^= x << 17;
      h[i] = static_cast<unsigned char>(x >> 24);
    }
  } else {
    std::memcpy(h, ma ? g_ma : g_world, kWindow);
  }
  for (size_t i = 0; i < 64 && !in.empty(); ++i) h[i] = in.U8();
  const size_t open_end = (offset + kTagBytes + 7) / 8 * 8;  // ASan poisons 8-byte granules
  POISON(g_scratch + open_end, kScratch - open_end);
  Call(h, ma, false);
  UNPOISON(g_scratch + open_end, kScratch - open_end);
}

// The live engine with bytes of its tag overwritten, restored afterwards.
void LiveInput(sharp::fuzz::ByteReader& in, bool ma) {
  unsigned char* h = ma ? g_ma : g_world;
  unsigned char saved[64];
  std::memcpy(saved, h, sizeof saved);
  const size_t at = in.U8() % kTagBytes;
  for (size_t i = at; i < kTagBytes && !in.empty(); ++i) h[i] = in.U8();
  Call(h, ma, true);
  std::memcpy(h, saved, sizeof saved);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(PrintCounts);
  const sharp::fuzz::AlignedFile sa = sharp::fuzz::ReadAlignedFile(std::getenv("SHARP_FUZZ_BLOB"));
  const sharp::fuzz::AlignedFile ma = sharp::fuzz::ReadAlignedFile(std::getenv("SHARP_FUZZ_MA_BLOB"));
  if (sharp_world_engine_init(g_world, sizeof g_world, sa.data, sa.size, nullptr, &g_live_world) != SHARP_STATUS_OK ||
      sharp_ma_engine_init(g_ma, sizeof g_ma, ma.data, ma.size, nullptr, &g_live_ma) != SHARP_STATUS_OK) {
    std::fprintf(stderr, "fuzz setup: set SHARP_FUZZ_BLOB and SHARP_FUZZ_MA_BLOB to the fixture blobs\n");
    std::exit(2);
  }
  std::memcpy(g_world_tag, g_world, sizeof g_world_tag);
  std::memcpy(g_ma_tag, g_ma, sizeof g_ma_tag);
  std::memset(&g_scene, 0, sizeof g_scene);
  g_scene.time_s = 1.0;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sharp::fuzz::ByteReader in(data, size);
  ++g_counts.inputs;
  const int mode = in.U8() % 5;
  const size_t offset = in.U8() % 64;
  const bool ma = (in.U8() & 1) != 0;
  if (mode <= 2) {
    ScratchInput(in, mode, offset, ma);
  } else if (mode == 3) {
    LiveInput(in, ma);
  } else {
    Call(ma ? g_world : g_ma, ma, false);  // the other type's live engine
  }
  return 0;
}
