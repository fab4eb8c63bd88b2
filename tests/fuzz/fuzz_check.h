// Contract checks for the fuzz targets: a violated property prints what was
// expected and aborts, which libFuzzer reports as a crash and saves the input.
// (Not assert(): RelWithDebInfo defines NDEBUG.)
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#define FUZZ_CHECK(cond, ...)                                                  \
  do {                                                                         \
    if (!(cond)) {                                                             \
      std::fprintf(stderr, "fuzz contract violated at %s:%d: %s\n", __FILE__, \
                   __LINE__, #cond);                                           \
      std::fprintf(stderr, "  " __VA_ARGS__);                                  \
      std::fprintf(stderr, "\n");                                              \
      std::abort();                                                            \
    }                                                                          \
  } while (0)

namespace cuetrack::fuzz {

// A parser threw something other than InputError: always a bug.
[[noreturn]] inline void unexpected_exception(const char* what) {
  std::fprintf(stderr, "fuzz contract violated: unexpected exception (not InputError): %s\n", what);
  std::abort();
}

}  // namespace cuetrack::fuzz
