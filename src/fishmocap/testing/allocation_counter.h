// Counts heap allocations, for tests that a per-call path allocates nothing
// once its buffers have grown. Include it in exactly one source file of a
// test binary: it replaces the global operator new of the whole binary, so
// such tests are kept apart from the others (and are not meaningful under
// valgrind, which replaces operator new itself).
#pragma once

#include <cstdlib>
#include <new>

namespace fishmocap::testing {

// Allocations made while `counting` is true.
inline bool allocation_counting = false;
inline long allocation_count = 0;

// Runs `call` and returns the number of allocations it made.
template <typename Call>
long CountAllocations(Call&& call) {
  allocation_count = 0;
  allocation_counting = true;
  call();
  allocation_counting = false;
  return allocation_count;
}

}  // namespace fishmocap::testing

// Out of line, so that the compiler does not pair an inlined malloc() and
// free() across them (-Wmismatched-new-delete).
__attribute__((noinline)) void* operator new(std::size_t size) {
  if (fishmocap::testing::allocation_counting) ++fishmocap::testing::allocation_count;
  if (void* memory = std::malloc(size ? size : 1)) return memory;
  throw std::bad_alloc();
}
__attribute__((noinline)) void operator delete(void* memory) noexcept { std::free(memory); }
__attribute__((noinline)) void operator delete(void* memory, std::size_t) noexcept { std::free(memory); }
