cuetrack_add_test(daemon_test SOURCES fps_gauge_test.cc tracker_state_test.cc LIBS cuetrack_app)
