cuetrack_add_test(features_test SOURCES appearance_test.cc LIBS cuetrack_features opencv_imgproc)
cuetrack_add_test(cnn_features_test SOURCES cnn_appearance_test.cc
  LIBS cuetrack_features cuetrack_scoring opencv_imgproc opencv_imgcodecs)
# the CNN of the second committed model set (models/cuenet-s2) against its golden file
add_test(NAME cnn_golden_cuenet_s2 COMMAND cnn_features_test --gtest_filter=*Golden*)
set_tests_properties(cnn_golden_cuenet_s2 PROPERTIES TIMEOUT 300
  ENVIRONMENT "CUETRACK_MODELS_DIR=${CMAKE_SOURCE_DIR}/models/cuenet-s2")
