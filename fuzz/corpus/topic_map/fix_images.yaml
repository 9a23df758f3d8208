# ego from GNSS + IMU, head pose from the driver camera
head:
  images: /cam
  headpose: {detector: blazeface}
ego: {fix: /fix, imu: /imu/data}
objects: {topic: /objects, fields: {id: id, class: type, x: x, y: y}}
defaults:
  drive: d1
