# Benchmarks measure; they never assert. Each area adds its own fragment
# bench/<area>.cmake, included here, so owners don't edit one shared list.
find_package(benchmark REQUIRED)
file(GLOB CUETRACK_BENCH_FRAGMENTS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
list(SORT CUETRACK_BENCH_FRAGMENTS)
foreach(f ${CUETRACK_BENCH_FRAGMENTS})
  include(${f})
endforeach()
