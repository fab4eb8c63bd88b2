feeds:
  - source: {name: a, uri: x}
  - source: {name: a, uri: y}
