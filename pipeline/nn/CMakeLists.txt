# Neural-network inference: CTW1 weight files (ctw), float LSTM/FC layers
# (lstm), the project's own CNN engine for plain convolutional ONNX graphs
# (native_cnn) and the CNN on XNNPACK (xnnpack_cnn). No OpenCV: the fuzz
# target of the CNN loaders links this library alone.
add_library(cuetrack_nn STATIC
  ctw.cc
  lstm.cc
  native_cnn.cc
  xnnpack_cnn.cc
)
target_link_libraries(cuetrack_nn PUBLIC cuetrack_core PRIVATE Eigen3::Eigen onnx_proto xnnpack::xnnpack)
