drive: lap_run_03
driver: alice
eye_point_m: [0.5, 0.4]
laps:
  - {lap: 1, start: 0.0, end: 60.0}
  - {lap: 2, start: 60.0, end: 120.5}
