%YAML:1.0
---
# Response: the simulator (sim/render.cc) encodes every image it renders with a pure power law,
# value = 255 * linear^(1/2.2), after blurring in linear light; tag corner refinement decodes it.
response: gamma
gamma: 2.2
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 600., 0., 3.2239999999999998e+02, 0., 6.0060000000000002e+02,
       2.3869999999999999e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.2000000000000000e-01, 8.0000000000000002e-02,
       5.0000000000000001e-04, -2.9999999999999997e-04,
       -1.0000000000000000e-02 ]
