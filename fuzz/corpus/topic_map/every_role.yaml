head: {pose: /dms/head_pose}
ego: {pose: /odom}
objects:
  topic: /tracks
  array: objects
  fields: {id: id, class: label, x: pose.position.x, y: pose.position.y, width: dimensions.y,
           length: dimensions.x}
  class_map: {0: vehicle, 1: pedestrian, 2: bike}
  frame: map
  tracked: false
defaults: {driver: B, eye_point_m: [0.5, 0.3], laps: [{lap: 2, start: 10, end: 20},
                                                      {lap: 1, start: 0, end: 10}]}
