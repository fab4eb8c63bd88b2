add_test(NAME training.smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh)
set_tests_properties(training.smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS not_cxx)
