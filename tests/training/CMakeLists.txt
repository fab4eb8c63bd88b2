add_test(NAME training.smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh)
set_tests_properties(training.smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS not_cxx)
# training/active_policy.py (the MDP's learned Active policy) on synthetic sequences; a few seconds, no data.
add_test(NAME training.active_policy COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/active_policy_test.py)
set_tests_properties(training.active_policy PROPERTIES TIMEOUT 60 LABELS not_cxx)
# training/report.py (the tables of docs/training.md) on the committed metrics files, into the build tree.
add_test(NAME training.report COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_test.py
         ${CMAKE_CURRENT_BINARY_DIR}/training.report)
set_tests_properties(training.report PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 LABELS "not_cxx;report")
