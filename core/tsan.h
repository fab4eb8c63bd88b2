// Happens-before annotations for ThreadSanitizer, for handoffs whose
// synchronisation lives in a library TSan cannot see: Debian's oneTBB is
// not instrumented, so TSan does not know that a tbb::parallel_pipeline
// stage finished with a packet before the next stage took it, nor that a
// tbb::parallel_for body ran after the caller prepared its data and before
// the caller reads the results. Without these, every such handoff is a false
// race report; with them, TSan still checks everything else the stages
// touch. They compile to nothing outside a -fsanitize=thread build.
//
//   tsan_release(&x);                              // before handing work over
//   tbb::parallel_for(r, tsan_task(&x, body));     // body: acquire .. release
//   tsan_acquire(&x);                              // after it returned
#pragma once

#if defined(__SANITIZE_THREAD__)
#define CUETRACK_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define CUETRACK_TSAN 1
#endif
#endif

#ifdef CUETRACK_TSAN
#include <sanitizer/tsan_interface.h>
#endif

#include <utility>

namespace cuetrack {

// What this thread did so far happens before whatever a later
// tsan_acquire(key) on another thread does.
inline void tsan_release(const void* key) {
#ifdef CUETRACK_TSAN
  __tsan_release(const_cast<void*>(key));
#else
  (void)key;
#endif
}

inline void tsan_acquire(const void* key) {
#ifdef CUETRACK_TSAN
  __tsan_acquire(const_cast<void*>(key));
#else
  (void)key;
#endif
}

// Wraps a tbb::parallel_for body: each run acquires `key` (the caller's
// tsan_release before the loop) and releases it when done (for the caller's
// tsan_acquire after the loop). Outside TSan builds, the body itself.
template <class F>
auto tsan_task(const void* key, F&& body) {
#ifdef CUETRACK_TSAN
  return [key, body = std::forward<F>(body)](auto&&... args) {
    tsan_acquire(key);
    body(std::forward<decltype(args)>(args)...);
    tsan_release(key);
  };
#else
  (void)key;
  return std::forward<F>(body);
#endif
}

}  // namespace cuetrack
