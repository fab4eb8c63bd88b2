tracker:
  {x: 1}: 2
