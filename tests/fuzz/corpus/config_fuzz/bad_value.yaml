tracker:
  max_age: 0
