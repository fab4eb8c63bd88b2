# Neural-network inference: CTW1 weight files (ctw), float LSTM/FC layers
# (lstm), the project's own CNN engine for plain convolutional ONNX graphs
# (native_cnn), the CNN on XNNPACK (xnnpack_cnn), the ONNX reading both
# engines share (onnx_graph) and the one CPU-dispatch switch of the SIMD
# kernels (isa). No OpenCV: the fuzz target of the CNN loaders links this
# library alone.
add_library(cuetrack_nn STATIC
  ctw.cc
  isa.cc
  lstm.cc
  native_cnn.cc
  onnx_graph.cc
  xnnpack_cnn.cc
)
target_link_libraries(cuetrack_nn PUBLIC cuetrack_core PRIVATE Eigen3::Eigen onnx_proto xnnpack::xnnpack)
