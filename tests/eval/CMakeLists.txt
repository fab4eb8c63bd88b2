cuetrack_add_test(eval_test
  SOURCES metrics_reference_test.cc metrics_test.cc eval_command_test.cc component_matcher_test.cc
  LIBS cuetrack_eval nlohmann_json::nlohmann_json)
cuetrack_add_test(reid_eval_test SOURCES reid_eval_test.cc LIBS cuetrack_reid_eval opencv_imgcodecs)
