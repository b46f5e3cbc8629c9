// StreamSlots: the table that maps track ids to model streams, shared by the
// world-frame engines (WorldEngine, MultiAgentWorldEngine).
//
// Slots keyed by track id, each owning one model stream, plus `Spares` spare
// streams that are always reset. A new track runs on a spare (a fresh stream);
// only when its step succeeds does it take a slot, swapping streams with it
// (Adopt): the slot's old stream becomes the spare and must be reset by the
// caller. So a failed new track evicts nothing. The policy (why:
// docs/robustness.md, "Streams and slots"; followed by both engines):
//   * FreeStale: every slot whose last successful step is older than the
//     retention is freed at the start of an accepted step;
//   * Choose: the lowest free slot, else the least recently stepped slot that
//     is not protected this step (ties: lowest index), else -1.
// Plain data (trivially copyable): an engine can plan a step on a copy and
// commit it by assignment, which makes a multi-row step atomic.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp::engine {

// One stream slot (plain data without padding bytes, so tests can memcmp it).
struct WorldSlot {
  int64_t track_id;    // the target it belongs to (0 when free)
  double last_step_s;  // time_s of its last successful step (0 when free)
  int32_t stream;      // the model stream holding its memory
  int32_t used;        // 1 = held by track_id, 0 = free
};

template <int Slots, int Spares>
class StreamSlots {
 public:
  static constexpr int kSlots = Slots;
  static constexpr int kSpares = Spares;
  static constexpr int kStreams = Slots + Spares;
  static_assert(Slots >= 1 && Spares >= 1, "at least one slot and one spare stream");

  StreamSlots() { Reset(); }

  // Slot i holds stream i; the spares are streams kSlots.. (the caller resets every stream).
  void Reset() {
    for (int i = 0; i < kSlots; ++i) {
      slots_[i] = WorldSlot{0, 0.0, i, 0};
      protected_[i] = 0;
    }
    for (int j = 0; j < kSpares; ++j) spares_[j] = kSlots + j;
  }

  const WorldSlot& slot(int i) const { return slots_[i]; }
  int spare(int j) const { return spares_[j]; }

  int Find(int64_t track_id) const {
    for (int i = 0; i < kSlots; ++i) {
      if (slots_[i].used && slots_[i].track_id == track_id) return i;
    }
    return -1;
  }

  // Frees slot i (reset_stream(stream) forgets its memory).
  template <class ResetFn>
  void Free(int i, ResetFn&& reset_stream) {
    reset_stream(slots_[i].stream);
    slots_[i].used = 0;
    slots_[i].track_id = 0;
    slots_[i].last_step_s = 0.0;
  }

  // Start of an accepted step: frees the slots older than retention_s and
  // clears every protection.
  template <class ResetFn>
  void FreeStale(double time_s, double retention_s, ResetFn&& reset_stream) {
    for (int i = 0; i < kSlots; ++i) {
      protected_[i] = 0;
      if (slots_[i].used && time_s - slots_[i].last_step_s > retention_s) Free(i, reset_stream);
    }
  }

  void Protect(int i) { protected_[i] = 1; }
  bool is_protected(int i) const { return protected_[i] != 0; }

  // A slot for a new track (see the policy above); -1 if none.
  int Choose() const {
    for (int i = 0; i < kSlots; ++i) {
      if (!slots_[i].used) return i;
    }
    int best = -1;
    for (int i = 0; i < kSlots; ++i) {
      if (protected_[i]) continue;
      if (best < 0 || slots_[i].last_step_s < slots_[best].last_step_s) best = i;
    }
    return best;
  }

  // A successful step of the slot's track.
  void Touch(int i, double time_s) { slots_[i].last_step_s = time_s; }

  // A new track that ran on spare j takes slot i (and its protection); the
  // slot's previous stream becomes spare j and is returned: reset it.
  int Adopt(int i, int64_t track_id, double time_s, int j) {
    const int old_stream = slots_[i].stream;
    slots_[i] = WorldSlot{track_id, time_s, spares_[j], 1};
    spares_[j] = old_stream;
    protected_[i] = 1;
    return old_stream;
  }

 private:
  WorldSlot slots_[size_t{kSlots}];
  int32_t spares_[size_t{kSpares}];
  uint8_t protected_[size_t{kSlots}];
};

}  // namespace sharp::engine
