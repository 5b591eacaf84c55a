format: auvslam-dataset
format_version: 1
name: bad-unknown_beacon
frames:
  world: ned
units:
  length: m
  angle: rad
  time: s
streams:
  groundtruth:
    file: groundtruth.tum
  depth:
    file: depth.csv
  dvl:
    file: dvl.csv
  lbl:
    file: lbl.csv
  multibeam:
    file: multibeam.bin
beacons:
  - id: 1
    position_m: [0, 0, 30]
