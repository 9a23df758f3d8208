vehicle:
  [a]: 1
