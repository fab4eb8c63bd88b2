// How much slower this test binary runs than a plain build: 10 under
// AddressSanitizer or ThreadSanitizer (docs/sanitizers.md measures 5-15x),
// 1 otherwise. Tests scale their deadlines and their "does not block" upper
// bounds by it; a bound that still fails under a sanitizer is a real stall.
#pragma once

namespace testing_util {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr int kSanitizerSlowdown = 10;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr int kSanitizerSlowdown = 10;
#else
inline constexpr int kSanitizerSlowdown = 1;
#endif
#else
inline constexpr int kSanitizerSlowdown = 1;
#endif

}  // namespace testing_util
