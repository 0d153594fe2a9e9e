%YAML:1.0
---
# The reference camera of the tool library (paper A, 3.2): a distortion-free pinhole looking
# straight at a tool 500 mm away, 2 px/mm on the tool (f = 1000 px), 600x160 px.
image_width: 600
image_height: 160
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1000., 0., 299.5, 0., 1000., 79.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
