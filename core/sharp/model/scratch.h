// Carving named buffers out of one caller-provided float arena.
//
// Blocks state their need as a constexpr count of floats (each buffer padded
// to 16 floats = 64 bytes, so every buffer stays 64-byte aligned when the
// arena is); the engine owns one arena of the largest need and passes it
// down. Take() past the end is a programming error (the capacities are
// compile-time), so it traps instead of returning a status.
#pragma once

#include <cstddef>

namespace sharp::model {

constexpr size_t Pad16(size_t n) { return (n + 15) / 16 * 16; }

constexpr size_t MaxOf(size_t a, size_t b) { return a > b ? a : b; }

class Scratch {
 public:
  Scratch(float* base, size_t capacity) : base_(base), capacity_(capacity) {}

  float* Take(size_t n) {
    const size_t padded = Pad16(n);
    if (padded > capacity_ - used_) __builtin_trap();  // GCOVR_EXCL_BR_LINE capacity-trap
    float* p = base_ + used_;
    used_ += padded;
    return p;
  }
  // The rest of the arena, for a callee with its own layout.
  Scratch Rest() const { return Scratch(base_ + used_, capacity_ - used_); }
  float* base() const { return base_ + used_; }
  size_t remaining() const { return capacity_ - used_; }

 private:
  float* base_;
  size_t capacity_;
  size_t used_ = 0;
};

}  // namespace sharp::model
