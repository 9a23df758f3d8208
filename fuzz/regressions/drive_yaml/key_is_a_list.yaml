driver: a
[a]: 1
