# libFuzzer targets (docs/fuzzing.md), one per parser of outside input. Each
# links only the library it exercises. Built with CUETRACK_FUZZ=ON (clang,
# ASan + UBSan); scripts/fuzz.sh builds them and runs each for a bounded time
# from a copy of its committed corpus (corpus/<target>/, dictionary
# <target>.dict).
add_custom_target(cuetrack_fuzzers)

function(cuetrack_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(cuetrack_fuzzers ${name})
endfunction()

# det.txt, gt.txt and result files (core/mot_format).
cuetrack_add_fuzzer(mot_format_fuzz SOURCES mot_format_fuzz.cc LIBS cuetrack_core)
# seqinfo.ini (core/seqinfo).
cuetrack_add_fuzzer(seqinfo_fuzz SOURCES seqinfo_fuzz.cc LIBS cuetrack_core)
# The YAML config loader (config/).
cuetrack_add_fuzzer(config_fuzz SOURCES config_fuzz.cc LIBS cuetrack_config)
# Track stream messages: validate_message on received lines, and
# encode -> validate/parse round trips (net/messages).
cuetrack_add_fuzzer(messages_fuzz SOURCES messages_fuzz.cc LIBS cuetrack_net nlohmann_json::nlohmann_json)
# What the track server reads from clients: the token handshake, against a
# real TrackServer on a Unix socket (net/track_server).
cuetrack_add_fuzzer(track_server_fuzz SOURCES track_server_fuzz.cc LIBS cuetrack_net nlohmann_json::nlohmann_json)
# HTTP requests against a real HttpServer on loopback (net/http_server).
cuetrack_add_fuzzer(http_fuzz SOURCES http_fuzz.cc LIBS cuetrack_http)
# The daemon's stream as `cuetrack watch` reads it: a fake daemon sends the
# input, run_watch reads, validates and summarises it (net/watch).
cuetrack_add_fuzzer(watch_fuzz SOURCES watch_fuzz.cc LIBS cuetrack_net)
# Tracker snapshots read from the state directory at start
# (pipeline/association/tracker_snapshot).
cuetrack_add_fuzzer(snapshot_fuzz SOURCES snapshot_fuzz.cc LIBS cuetrack_association)
# The CNN loaders (a model file named in the config): ONNX's reader and the
# graph checks of the native engine and of the XNNPACK path, without OpenCV.
cuetrack_add_fuzzer(native_cnn_fuzz SOURCES native_cnn_fuzz.cc LIBS cuetrack_nn)
