// Counts heap allocations made through operator new / malloc-backed new in this process, so that
// benchmarks and tests can assert "0 allocations per control cycle".
#pragma once
#include <cstdint>
namespace chore {
uint64_t heapAllocations();
// false in a build with AddressSanitizer, which owns malloc: nothing is counted there
bool heapCounting();
// bytes requested from malloc since start (gross: frees are not subtracted)
uint64_t heapBytesAllocated();
}
