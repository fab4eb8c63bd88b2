# The sink interface (sink.h), the results file (mot_result_writer) and the
# relay the daemon retargets on reloads (relay_sink.h). Network sinks: net/.
add_library(cuetrack_output STATIC mot_result_writer.cc)
target_link_libraries(cuetrack_output PUBLIC cuetrack_frame)
