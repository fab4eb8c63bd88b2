# The track stream: encoding/schema, the TCP server (real loopback clients),
# the sink that feeds it, and `cuetrack watch`. Loopback only, ephemeral
# ports, bounded waits.
cuetrack_add_test(test_net
  SOURCES messages_test.cc stream_sink_test.cc track_server_test.cc track_server_unix_socket_test.cc watch_test.cc
  LIBS cuetrack_net nlohmann_json::nlohmann_json)
# MQTT output against a real mosquitto broker each test starts on a free
# loopback port (skips when /usr/sbin/mosquitto is absent). Bounded waits.
cuetrack_add_test(test_mqtt SERIAL
  SOURCES mqtt_publisher_test.cc
  LIBS cuetrack_mqtt PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json)

# The HTTP port: endpoint content (parsed metrics, health, JSON), the
# server with real loopback HTTP/WebSocket clients (Boost.Beast), and the
# viewer's sink and encoder thread on their own.
find_package(Boost 1.74 REQUIRED)
cuetrack_add_test(test_http
  SOURCES http_endpoints_test.cc http_server_test.cc jpeg_encoder_test.cc viewer_sink_test.cc
  LIBS cuetrack_http nlohmann_json::nlohmann_json Boost::headers opencv_imgcodecs opencv_imgproc)

# The viewer's browser test (node + chromium) lives in tests/viewer/; its
# server is a tool of that test only (not built with CUETRACK_BUILD_TOOLS=OFF).
if(CUETRACK_BUILD_TOOLS)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../viewer ${CMAKE_BINARY_DIR}/tests/viewer)
endif()
