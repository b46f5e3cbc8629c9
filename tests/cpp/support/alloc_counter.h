// Counting heap allocations in tests.
//
// alloc_counter.cpp replaces the global operator new / new[] / delete /
// delete[] (every standard variant: sized, aligned, nothrow) with versions
// that count each allocation in process-wide atomics, then forward to
// malloc / aligned allocation. Any test binary that links this file (it is
// pulled in by using AllocationCounter) counts every C++ heap allocation.
// malloc called directly (not through operator new) is NOT counted.
//
//   sharp::testing::AllocationCounter counter;
//   DoWork();
//   EXPECT_EQ(counter.count(), 0u);
#pragma once

#include <cstddef>
#include <cstdint>

namespace sharp::testing {

// Allocations (successful calls of any operator new) since process start,
// over all threads.
uint64_t TotalAllocations();
// Bytes requested by those allocations.
uint64_t TotalAllocatedBytes();
// Deallocations (calls of any operator delete with a non-null pointer).
uint64_t TotalDeallocations();

// Counts the allocations made, by any thread, between its construction (or
// the last Restart()) and each call of count().
class AllocationCounter {
 public:
  AllocationCounter() { Restart(); }
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;

  void Restart() {
    start_count_ = TotalAllocations();
    start_bytes_ = TotalAllocatedBytes();
  }
  uint64_t count() const { return TotalAllocations() - start_count_; }
  uint64_t bytes() const { return TotalAllocatedBytes() - start_bytes_; }

 private:
  uint64_t start_count_ = 0;
  uint64_t start_bytes_ = 0;
};

}  // namespace sharp::testing
