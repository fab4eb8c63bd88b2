source: {uri: video.avi}
server:
  host: 0.0.0.0
  port: 7879
  token: "hunter2"
  auth_timeout_ms: 500
  unix_path: /run/cuetrack/stream.sock
  client_queue: 16
  slow_client_policy: drop_oldest
http: {enabled: true, port: 8081, viewer_fps: 10, jpeg_quality: 80, viewer_trail: 0}
mqtt:
  enabled: true
  host: broker
  qos: 1
  topic_prefix: cuetrack/site1
  reconnect_min_s: 1
  reconnect_max_s: 30
log: {level: debug}
