# cuetrack_add_test(NAME [SERIAL] SOURCES a.cc b.cc LIBS lib1 lib2)
# One GoogleTest binary per source area; each test case is registered with
# CTest. Tests find the shared data and the built binaries through compile
# definitions, and skip with a clear message where data is absent. SERIAL:
# its cases measure rates or timing against a real peer, so ctest -j runs
# them alone (RUN_SERIAL), never beside another test's load (under TSan the
# 64-client load test and the slow-broker test failed once each beside a
# compile).
include(GoogleTest)
find_package(GTest REQUIRED)

function(cuetrack_add_test name)
  cmake_parse_arguments(T "SERIAL" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CUETRACK_SHARED_DIR="${CUETRACK_SHARED_DIR}"
    CUETRACK_VTEST="${CUETRACK_VTEST}"
    CUETRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CUETRACK_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(_props TIMEOUT 300)
  if(T_SERIAL)
    list(APPEND _props RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES ${_props})
endfunction()
