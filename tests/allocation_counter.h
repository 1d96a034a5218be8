// Counts the heap allocations of a test binary: replaces the global operator
// new / delete (operator new only: the code under test is C++). Include it in
// exactly one translation unit of the binary (the replacement functions are
// defined here, not inline), then read g_allocations around the code measured.
#ifndef WIREPOSE_TESTS_ALLOCATION_COUNTER_H_
#define WIREPOSE_TESTS_ALLOCATION_COUNTER_H_

#include <atomic>
#include <cstdlib>
#include <new>

static std::atomic<long> g_allocations{0};
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

#endif  // WIREPOSE_TESTS_ALLOCATION_COUNTER_H_
