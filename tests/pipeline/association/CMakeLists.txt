cuetrack_add_test(association_test
  SOURCES tracker_test.cc alloc_test.cc
  LIBS cuetrack_association)
# The MDP lifecycle and its optical-flow tracker (docs/mdp.md).
cuetrack_add_test(mdp_test
  SOURCES mdp_flow_test.cc mdp_test.cc mdp_alloc_test.cc
  LIBS cuetrack_association opencv_imgproc opencv_imgcodecs)
# Tuning aid for the MDP (not a test): see docs/mdp.md.
if(CUETRACK_BUILD_TOOLS)
  add_executable(mdp_eval mdp_eval.cc)
  target_link_libraries(mdp_eval PRIVATE cuetrack_association cuetrack_features opencv_imgcodecs)
  set_target_properties(mdp_eval PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()
