# CUETRACK_FUZZ: the libFuzzer targets of tests/fuzz (docs/fuzzing.md).
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ \
#         -DCUETRACK_FUZZ=ON -DCUETRACK_SANITIZE=address,undefined \
#         -DCUETRACK_BUILD_TESTS=OFF -DCUETRACK_BUILD_BENCH=OFF
#   cmake --build build-fuzz --target cuetrack_fuzzers
# Every library is compiled with libFuzzer's coverage instrumentation
# (-fsanitize=fuzzer-no-link) on top of CUETRACK_SANITIZE; only the fuzz
# executables link the libFuzzer driver (-fsanitize=fuzzer).
option(CUETRACK_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)
if(CUETRACK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CUETRACK_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT CUETRACK_SANITIZE MATCHES "address")
    message(FATAL_ERROR "CUETRACK_FUZZ needs -DCUETRACK_SANITIZE=address,undefined (got '${CUETRACK_SANITIZE}')")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  message(STATUS "cuetrack: libFuzzer targets (tests/fuzz)")
endif()
