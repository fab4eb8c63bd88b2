tracker:
  max_agee: 3
