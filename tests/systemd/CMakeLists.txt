add_test(NAME systemd.unit_security
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/security.sh ${CMAKE_SOURCE_DIR}/systemd/cuetrackd.service)
set_tests_properties(systemd.unit_security PROPERTIES SKIP_RETURN_CODE 77 LABELS not_cxx)
