// Interposes glibc's malloc family (operator new and Eigen's aligned_malloc both end there) and
// counts calls. Linked only into the chore executable and the tests that assert on it.
#include "alloc_counter.hpp"

#include <atomic>
#include <cstddef>

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
}

#if defined(__SANITIZE_ADDRESS__)
#define CHORE_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CHORE_ASAN 1
#endif
#endif

namespace {
std::atomic<uint64_t> g_allocs{0};
std::atomic<uint64_t> g_bytes{0};
}

namespace chore {
uint64_t heapAllocations() { return g_allocs.load(std::memory_order_relaxed); }
uint64_t heapBytesAllocated() { return g_bytes.load(std::memory_order_relaxed); }
#ifdef CHORE_ASAN
bool heapCounting() { return false; }
}  // namespace chore
#else
bool heapCounting() { return true; }
}  // namespace chore

extern "C" {
void* malloc(size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(n, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(a * b, std::memory_order_relaxed);
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(n, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void* memalign(size_t a, size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, size_t a, size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(n, std::memory_order_relaxed);
  void* p = __libc_memalign(a, n);
  if (!p) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void* aligned_alloc(size_t a, size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(a, n);
}
}
#endif  // CHORE_ASAN (its allocator's chunks freed by glibc's free crashed every process)
