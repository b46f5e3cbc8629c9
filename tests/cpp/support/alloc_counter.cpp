#include "support/alloc_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

namespace sharp::testing {
namespace {

std::atomic<uint64_t> g_allocations{0};
std::atomic<uint64_t> g_allocated_bytes{0};
std::atomic<uint64_t> g_deallocations{0};

void* Allocate(std::size_t size, std::size_t alignment) {
  if (size == 0) size = 1;  // operator new must return a unique non-null pointer
  void* p = nullptr;
  if (alignment <= alignof(std::max_align_t)) {
    p = std::malloc(size);
  } else {
    // posix_memalign, unlike aligned_alloc, accepts any size; release with free().
    if (posix_memalign(&p, alignment, size) != 0) p = nullptr;
  }
  if (p != nullptr) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    g_allocated_bytes.fetch_add(size, std::memory_order_relaxed);
  }
  return p;
}

// The throwing forms: retry through the new_handler as the standard requires.
void* AllocateOrThrow(std::size_t size, std::size_t alignment) {
  for (;;) {
    if (void* p = Allocate(size, alignment)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void* AllocateNoThrow(std::size_t size, std::size_t alignment) noexcept {
  try {
    return AllocateOrThrow(size, alignment);
  } catch (...) {
    return nullptr;
  }
}

void Release(void* p) noexcept {
  if (p == nullptr) return;
  g_deallocations.fetch_add(1, std::memory_order_relaxed);
  std::free(p);
}

}  // namespace

uint64_t TotalAllocations() { return g_allocations.load(std::memory_order_relaxed); }
uint64_t TotalAllocatedBytes() { return g_allocated_bytes.load(std::memory_order_relaxed); }
uint64_t TotalDeallocations() { return g_deallocations.load(std::memory_order_relaxed); }

}  // namespace sharp::testing

using sharp::testing::AllocateNoThrow;
using sharp::testing::AllocateOrThrow;
using sharp::testing::Release;

namespace {
constexpr std::size_t kDefault = alignof(std::max_align_t);
std::size_t A(std::align_val_t a) { return static_cast<std::size_t>(a); }
}  // namespace

// Allocation.
void* operator new(std::size_t n) { return AllocateOrThrow(n, kDefault); }
void* operator new[](std::size_t n) { return AllocateOrThrow(n, kDefault); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return AllocateNoThrow(n, kDefault); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return AllocateNoThrow(n, kDefault); }
void* operator new(std::size_t n, std::align_val_t a) { return AllocateOrThrow(n, A(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return AllocateOrThrow(n, A(a)); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return AllocateNoThrow(n, A(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return AllocateNoThrow(n, A(a));
}

// Deallocation (every pointer came from malloc or posix_memalign: free() releases all).
void operator delete(void* p) noexcept { Release(p); }
void operator delete[](void* p) noexcept { Release(p); }
void operator delete(void* p, std::size_t) noexcept { Release(p); }
void operator delete[](void* p, std::size_t) noexcept { Release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { Release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { Release(p); }
void operator delete(void* p, std::align_val_t) noexcept { Release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { Release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { Release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { Release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { Release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { Release(p); }
