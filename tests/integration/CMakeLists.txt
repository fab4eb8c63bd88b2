# Runs the built binaries; they must be built first.
cuetrack_add_test(integration_test
  SOURCES daemon_test.cc
  LIBS cuetrack_config cuetrack_net nlohmann_json::nlohmann_json)
add_dependencies(integration_test cuetrack cuetrackd)
