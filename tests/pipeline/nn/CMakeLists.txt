# tests of pipeline/nn: the CNN engines against cv::dnn and torch (fixtures in data/,
# made by make_*_fixture.py), their loaders on bad graphs.
cuetrack_add_test(native_cnn_test SOURCES native_cnn_test.cc LIBS cuetrack_nn cuetrack_features onnx_proto)
cuetrack_add_test(xnnpack_cnn_test SOURCES xnnpack_cnn_test.cc LIBS cuetrack_nn cuetrack_features onnx_proto)
