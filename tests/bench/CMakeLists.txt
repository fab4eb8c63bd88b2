# The Python reference trackers of bench/reference_trackers (docs/comparison.md): behaviour on synthetic det files.
add_test(NAME bench.reference_trackers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reference_trackers_test.py)
set_tests_properties(bench.reference_trackers PROPERTIES TIMEOUT 60 LABELS not_cxx)

# The commands that write pages of docs/, each on the smallest input that exercises it, into a scratch folder
# of the build tree (never into docs/). They run the built binaries: the test names the target's file, so it
# uses this build's binary and is not run while that file is missing. Labelled not_cxx (the sanitizer suites
# skip them: the C++ they run has its own tests) and report (ctest -L report runs them alone). Exit 77:
# skipped, the reason printed (no research data, no matplotlib).
function(cuetrack_report_test name script target)
  add_test(NAME ${name} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/${script} $<TARGET_FILE:${target}>
           ${CMAKE_CURRENT_BINARY_DIR}/${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 LABELS "not_cxx;report"
                       REQUIRED_FILES $<TARGET_FILE:${target}> ENVIRONMENT "CUETRACK_DATA=${CUETRACK_SHARED_DIR}/data")
endfunction()
cuetrack_report_test(bench.accuracy_report accuracy_report_test.py cuetrack)
cuetrack_report_test(bench.compare_trackers compare_trackers_test.py cuetrack)
cuetrack_report_test(bench.active_policy_eval active_policy_eval_test.py cuetrack)
if(CUETRACK_BUILD_BENCH)
  cuetrack_report_test(bench.plot_scaling plot_scaling_test.py scaling_bench)
endif()
cuetrack_report_test(bench.e2e e2e_test.py cuetrack)
cuetrack_report_test(bench.tune_tracker tune_tracker_test.py cuetrack)
