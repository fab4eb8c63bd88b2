# cuetrack_add_test(NAME SOURCES a.cc b.cc LIBS lib1 lib2)
# One GoogleTest binary per source area; each test case is registered with
# CTest. Tests find the shared data and the built binaries through
# compile definitions, and skip with a clear message where data is absent.
include(GoogleTest)
find_package(GTest REQUIRED)

function(cuetrack_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CUETRACK_SHARED_DIR="${CUETRACK_SHARED_DIR}"
    CUETRACK_VTEST="${CUETRACK_VTEST}"
    CUETRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CUETRACK_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 300)
endfunction()
