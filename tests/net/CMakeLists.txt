# The track stream: encoding/schema, the TCP server (real loopback clients),
# and `cuetrack watch`. Loopback only, ephemeral ports, bounded waits.
cuetrack_add_test(test_net
  SOURCES messages_test.cc server_test.cc watch_test.cc
  LIBS cuetrack_net nlohmann_json::nlohmann_json)
# MQTT output against a real mosquitto broker each test starts on a free
# loopback port (skips when /usr/sbin/mosquitto is absent). Bounded waits.
cuetrack_add_test(test_mqtt
  SOURCES mqtt_publisher_test.cc
  LIBS cuetrack_mqtt PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json)
