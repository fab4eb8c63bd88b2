# tests of pipeline/nn: CTW1 files, the LSTM/FC layers against a double reference,
# the CNN engines against cv::dnn and torch (fixtures in data/, made by
# make_*_fixture.py) and their loaders on bad graphs; each kernel the CPU runs.
cuetrack_add_test(nn_test
  SOURCES ctw_test.cc lstm_test.cc native_cnn_test.cc xnnpack_cnn_test.cc
  LIBS cuetrack_nn cuetrack_features onnx_proto)
