// Parallel loops on TBB that ThreadSanitizer can follow.
//
// libtbb is not instrumented, so TSan sees neither edge a parallel loop makes: what the caller
// wrote before the loop happens before every task body, and every body happens before what the
// caller does after it. Without them each loop reads as a race on its own inputs and outputs.
// These wrappers state both edges with TSan's happens-before annotations (nothing in other
// builds), so the races TSan reports in a TSan build are between the loop bodies themselves.
// Use them instead of tbb::parallel_for, and call them qualified (interact2ar::parallel_for):
// argument-dependent lookup would also find tbb's own.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#if defined(__SANITIZE_THREAD__)
#define INTERACT2AR_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define INTERACT2AR_TSAN 1
#endif
#endif

#ifdef INTERACT2AR_TSAN
extern "C" void AnnotateHappensBefore(const char* file, int line, const volatile void* address);
extern "C" void AnnotateHappensAfter(const char* file, int line, const volatile void* address);
#endif

namespace interact2ar {

namespace detail {
inline void happens_before([[maybe_unused]] const volatile void* address) {
#ifdef INTERACT2AR_TSAN
  AnnotateHappensBefore(__FILE__, __LINE__, address);
#endif
}
inline void happens_after([[maybe_unused]] const volatile void* address) {
#ifdef INTERACT2AR_TSAN
  AnnotateHappensAfter(__FILE__, __LINE__, address);
#endif
}
}  // namespace detail

// tbb::parallel_for over a blocked range: body(const Range&).
template <class Range, class Body>
void parallel_for(const Range& range, const Body& body) {
  char fork = 0, join = 0;
  detail::happens_before(&fork);
  tbb::parallel_for(range, [&](const Range& part) {
    detail::happens_after(&fork);
    body(part);
    detail::happens_before(&join);
  });
  detail::happens_after(&join);
}

// tbb::parallel_for over the indices first..last-1: body(index).
template <class Index, class Body>
void parallel_for(Index first, Index last, const Body& body) {
  interact2ar::parallel_for(tbb::blocked_range<Index>(first, last), [&](const tbb::blocked_range<Index>& part) {
    for (Index i = part.begin(); i != part.end(); ++i) body(i);
  });
}

}  // namespace interact2ar
