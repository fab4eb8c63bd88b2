# Browser test of the live viewer: a small server with synthetic feeds and a
# headless Debian chromium driven by playwright-core (npm). run.sh exits 77
# (skipped) when node, npm or chromium is absent.
add_executable(viewer_test_server viewer_test_server.cc)
target_link_libraries(viewer_test_server PRIVATE cuetrack_http opencv_imgproc)
set_target_properties(viewer_test_server PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME viewer_browser
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:viewer_test_server> ${CMAKE_BINARY_DIR}/tests/viewer)
set_tests_properties(viewer_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS not_cxx)
