// The one CPU-dispatch switch of pipeline/nn: which SIMD kernels the LSTM/FC
// products (lstm.h, gemm_rowmajor) and the native CNN's convolutions
// (native_cnn.h) run. The CPU is asked once (x86-64: AVX-512F, AVX2 + FMA);
// tests and benchmarks can cap the choice to compare the kernels.
#pragma once

#include <string>

namespace cuetrack {

// The widest kernels the CPU runs within the cap: 2 = AVX-512, 1 = AVX2 + FMA, 0 = portable.
int kernel_isa();
// Caps it: 2 = AVX-512 when the CPU has it (the default), 1 = AVX2 at most, 0 = portable.
void limit_kernel_isa(int level);
// The kernels in use: "avx512", "avx2" or "portable".
std::string kernel_isa_name();

}  // namespace cuetrack
