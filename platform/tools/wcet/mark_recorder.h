// The engine's timing hook (sharp/timing_hook.h) as sharp_wcet uses it: every
// mark with its CLOCK_MONOTONIC time into a buffer allocated before the
// measurement (nothing allocates inside a step), and the blocks' durations
// paired from those marks afterwards.
//
// Thread-safe as timing_hook.h asks: an atomic index, so workers of a
// TaskRunner may mark at once. Marks past the capacity are counted, not kept.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "sharp/timing_hook.h"

namespace sharp::wcet {

struct MarkRecord {
  uint64_t t_ns;     // MonotonicNanos() when the mark came
  int32_t sample;    // the measured step it belongs to
  TimingMark mark;
};

// One block occurrence: begin and end marks of one worker.
struct BlockTime {
  int32_t sample;
  TimingMark begin;  // block, row, stream, worker (end is false)
  uint64_t wall_ns;  // end - begin
};

class MarkRecorder {
 public:
  // Room for `capacity` marks (allocated here); false when the memory is
  // not there. Until then, and between steps, the hook only counts.
  bool Reserve(size_t capacity);
  // The hook to hand to the engine's SetTimingHook.
  TimingHook Hook();
  // Marks from now on belong to measured step `sample`; -1: count only.
  void SetSample(int32_t sample) { sample_.store(sample, std::memory_order_relaxed); }

  size_t counted() const { return counted_.load(); }  // every mark since the start
  size_t dropped() const { return dropped_.load(); }  // measured marks past the capacity
  size_t size() const;

  // The kept marks paired per worker like brackets, in begin order;
  // *unpaired: marks without their partner.
  std::vector<BlockTime> Blocks(size_t* unpaired) const;

 private:
  static constexpr int kMaxWorkerIds = 64;  // TaskRunner workers (WorkerPool::kMaxThreads)
  static void OnMark(void* ctx, const TimingMark& m);

  std::unique_ptr<MarkRecord[]> records_;
  size_t capacity_ = 0;
  std::atomic<size_t> next_{0};
  std::atomic<size_t> counted_{0};
  std::atomic<size_t> dropped_{0};
  std::atomic<int32_t> sample_{-1};
};

}  // namespace sharp::wcet
