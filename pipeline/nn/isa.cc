#include "pipeline/nn/isa.h"

#include <atomic>

namespace cuetrack {
namespace {

std::atomic<int> g_max_isa{2};

#if defined(__x86_64__) && defined(__GNUC__)
bool has_avx512() {
  static const bool ok = __builtin_cpu_supports("avx512f");
  return ok;
}
bool has_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
}
#else
bool has_avx512() { return false; }
bool has_avx2() { return false; }
#endif

}  // namespace

int kernel_isa() {
  const int cap = g_max_isa.load(std::memory_order_relaxed);
  if (cap >= 2 && has_avx512()) return 2;
  if (cap >= 1 && has_avx2()) return 1;
  return 0;
}

void limit_kernel_isa(int level) { g_max_isa = level; }

std::string kernel_isa_name() {
  switch (kernel_isa()) {
    case 2: return "avx512";
    case 1: return "avx2";
    default: return "portable";
  }
}

}  // namespace cuetrack
