cuetrack_add_test(scoring_test
  SOURCES similarity_test.cc
  LIBS cuetrack_scoring)
cuetrack_add_test(learned_test
  SOURCES learned_model_test.cc learned_similarity_test.cc learned_similarity_tracking_test.cc
  LIBS cuetrack_association cuetrack_scoring cuetrack_features opencv_imgcodecs)
cuetrack_add_test(learned_alloc_test
  SOURCES learned_similarity_alloc_test.cc
  LIBS cuetrack_scoring)
# the second committed model set (models/cuenet-s2: faster CNN, docs/training.md) against its golden files
add_test(NAME learned_golden_cuenet_s2 COMMAND learned_test --gtest_filter=Golden.*)
set_tests_properties(learned_golden_cuenet_s2 PROPERTIES TIMEOUT 300
  ENVIRONMENT "CUETRACK_MODELS_DIR=${CMAKE_SOURCE_DIR}/models/cuenet-s2")
