# The Python reference trackers of bench/reference_trackers (docs/comparison.md): behaviour on synthetic det files.
add_test(NAME bench.reference_trackers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reference_trackers_test.py)
set_tests_properties(bench.reference_trackers PROPERTIES TIMEOUT 60 LABELS not_cxx)
