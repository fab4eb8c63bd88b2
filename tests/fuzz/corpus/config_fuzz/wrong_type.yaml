server:
  port: 2.5
  host: [a]
