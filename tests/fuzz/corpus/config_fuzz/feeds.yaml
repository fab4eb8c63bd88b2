detector: {kind: builtin}
feeds:
  - source: {name: entrance, uri: /srv/cam0.mp4, width: 640, height: 480, fps: 15}
  - source: {name: yard, uri: "rtsp://127.0.0.1:8554/yard"}
    tracker: {max_age: 50}
  - source: {name: replay, uri: /srv/video/day1.mp4, loop: true, realtime: true}
