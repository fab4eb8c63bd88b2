# Runs the built binaries; they must be built first.
cuetrack_add_test(integration_test
  SOURCES daemon_test.cc
  LIBS cuetrack_config cuetrack_net nlohmann_json::nlohmann_json)
add_dependencies(integration_test cuetrack cuetrackd)
# 64 stream clients and a stalled one against the real daemon, paced source
# (about 15 s per slow-client policy).
find_package(Boost 1.74 REQUIRED)
cuetrack_add_test(integration_load_test SERIAL
  SOURCES load_test.cc
  LIBS cuetrack_net nlohmann_json::nlohmann_json Boost::headers)
add_dependencies(integration_load_test cuetrackd)
# Faults (docs/faults.md): a feed moved away, a truncated det.txt, a full
# disk, SIGTERM mid-stream, kill -9 / SIGTERM with restore, bad snapshots.
cuetrack_add_test(integration_faults_test
  SOURCES faults_test.cc
  LIBS cuetrack_core cuetrack_net cuetrack_association nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
add_dependencies(integration_faults_test cuetrack cuetrackd)
