cuetrack_add_test(eval_test
  SOURCES eval_reference_test.cc eval_unit_test.cc eval_command_test.cc component_matcher_test.cc
  LIBS cuetrack_eval nlohmann_json::nlohmann_json)
