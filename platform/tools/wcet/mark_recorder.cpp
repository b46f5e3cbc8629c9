#include "mark_recorder.h"

#include <new>

#include "sharp_platform/clock.h"

namespace sharp::wcet {

bool MarkRecorder::Reserve(size_t capacity) {
  records_.reset(new (std::nothrow) MarkRecord[capacity]);
  capacity_ = records_ != nullptr ? capacity : 0;
  next_.store(0);
  dropped_.store(0);
  return records_ != nullptr;
}

TimingHook MarkRecorder::Hook() {
  TimingHook h;
  h.mark = &MarkRecorder::OnMark;
  h.ctx = this;
  return h;
}

void MarkRecorder::OnMark(void* ctx, const TimingMark& m) {
  const uint64_t t = platform::MonotonicNanos();  // first: the rest is the hook's own time
  MarkRecorder* r = static_cast<MarkRecorder*>(ctx);
  r->counted_.fetch_add(1, std::memory_order_relaxed);
  const int32_t sample = r->sample_.load(std::memory_order_relaxed);
  if (sample < 0) return;
  const size_t i = r->next_.fetch_add(1, std::memory_order_relaxed);
  if (i >= r->capacity_) {
    r->dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  r->records_[i] = MarkRecord{t, sample, m};
}

size_t MarkRecorder::size() const {
  const size_t n = next_.load();
  return n < capacity_ ? n : capacity_;
}

std::vector<BlockTime> MarkRecorder::Blocks(size_t* unpaired) const {
  const size_t n = size();
  std::vector<BlockTime> out;
  out.reserve(n / 2);
  // Per worker, the open blocks as indices into `out` (marks nest like brackets per worker).
  std::vector<std::vector<size_t>> open(static_cast<size_t>(kMaxWorkerIds));
  *unpaired = 0;
  for (size_t i = 0; i < n; ++i) {
    const MarkRecord& r = records_[i];
    const int32_t w = r.mark.worker;
    if (w < 0 || w >= kMaxWorkerIds) {
      ++*unpaired;
      continue;
    }
    std::vector<size_t>& stack = open[static_cast<size_t>(w)];
    if (!r.mark.end) {
      stack.push_back(out.size());
      out.push_back(BlockTime{r.sample, r.mark, r.t_ns});  // wall_ns holds the begin time until the end
      continue;
    }
    if (stack.empty() || out[stack.back()].begin.block != r.mark.block) {
      ++*unpaired;
      continue;
    }
    BlockTime& b = out[stack.back()];
    stack.pop_back();
    b.wall_ns = r.t_ns - b.wall_ns;
  }
  for (const std::vector<size_t>& stack : open) *unpaired += stack.size();
  // Blocks left open have no duration: drop them (counted above).
  std::vector<BlockTime> closed;
  closed.reserve(out.size());
  std::vector<bool> is_open(out.size(), false);
  for (const std::vector<size_t>& stack : open) {
    for (size_t j : stack) is_open[j] = true;
  }
  for (size_t j = 0; j < out.size(); ++j) {
    if (!is_open[j]) closed.push_back(out[j]);
  }
  return closed;
}

}  // namespace sharp::wcet
