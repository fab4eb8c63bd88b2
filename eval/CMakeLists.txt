# The MOTChallenge evaluator (CLEAR MOT, IDF1, HOTA) and the `cuetrack eval`
# command logic. nlohmann_json stays private: only eval_command.cc uses it.
add_library(cuetrack_eval STATIC metrics.cc component_matcher.cc eval_command.cc)
target_link_libraries(cuetrack_eval PUBLIC cuetrack_core PRIVATE nlohmann_json::nlohmann_json)
# `cuetrack reid-eval` (re-identification figures of an appearance model).
add_library(cuetrack_reid_eval STATIC reid_eval.cc)
target_link_libraries(cuetrack_reid_eval PUBLIC cuetrack_features cuetrack_core PRIVATE opencv_imgcodecs)
