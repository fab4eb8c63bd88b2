# daemon/: the app layer, the Daemon in-process on det-only sequences the tests write, the fps gauge,
# tracker state across restarts (the binaries themselves: tests/integration/).
cuetrack_add_test(daemon_test
  SOURCES app_test.cc daemon_test.cc fps_gauge_test.cc tracker_state_test.cc
  LIBS cuetrack_app nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
