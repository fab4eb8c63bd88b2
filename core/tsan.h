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

#include <type_traits>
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

// Wraps a tbb::parallel_for body so that TSan sees oneTBB's handoffs of it.
// oneTBB keeps the body in its task objects: the blocked_range form copies
// it into every start_for task, on the thread that splits the range, and a
// thread that steals the task runs it; the index form runs one body (the
// caller's) on every thread. Both handoffs happen in uninstrumented libtbb.
// Keyed on the wrapper's own address, which needs no memory read:
//   - constructing a copy acquires the source's key (and the old tenant's
//     key of the memory it is built in: oneTBB reuses task memory), copies,
//     then releases its own key;
//   - each run acquires its own key before reading any member, then runs
//     the body and releases `key` for the caller's tsan_acquire(key) after
//     the loop; destruction (after the last run) releases the reuse key.
// (Building the wrapper already releases the caller's work before the loop;
// the caller's own tsan_release(key) there is redundant, and harmless.)
// Runs never acquire what another run released, so two runs on different
// threads that touch the same memory unsynchronised are still a reported
// race (docs/sanitizers.md, "Suppressions"). Outside TSan builds,
// tsan_task returns the body itself.
#ifdef CUETRACK_TSAN
template <class F>
class TsanTask {
 public:
  TsanTask(const void* key, F&& body) : key_(key), body_(std::move(body)) { tsan_release(this); }
  TsanTask(const void* key, const F& body) : key_(key), body_(body) { tsan_release(this); }
  TsanTask(const TsanTask& o) : TsanTask(Copy{}, (enter(this, &o), o)) {}
  TsanTask& operator=(const TsanTask&) = delete;
  ~TsanTask() { tsan_release(reuse_key(this)); }

  template <class... A>
  void operator()(A&&... args) const {
    tsan_acquire(this);
    body_(std::forward<A>(args)...);
    tsan_release(key_);
  }

 private:
  struct Copy {};
  TsanTask(Copy, const TsanTask& o) : key_(o.key_), body_(o.body_) { tsan_release(this); }
  static const void* reuse_key(const TsanTask* t) { return reinterpret_cast<const char*>(t) + 1; }
  static void enter(const TsanTask* self, const TsanTask* src) {
    tsan_acquire(reuse_key(self));
    tsan_acquire(src);
  }

  const void* key_;
  F body_;
};
#endif

template <class F>
auto tsan_task(const void* key, F&& body) {
#ifdef CUETRACK_TSAN
  return TsanTask<std::decay_t<F>>(key, std::forward<F>(body));
#else
  (void)key;
  return std::forward<F>(body);
#endif
}

}  // namespace cuetrack
