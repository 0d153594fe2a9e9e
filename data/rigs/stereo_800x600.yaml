%YAML:1.0
---
# Response of both cameras: the simulator (sim/render.cc) encodes every image it renders with a
# pure power law, value = 255 * linear^(1/2.2), after blurring in linear light.
response: gamma
gamma: 2.2
image_width: 800
image_height: 600
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700., 0., 4.0119999999999999e+02, 0., 7.0039999999999998e+02,
       2.9860000000000002e+02, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.9999999999999997e-02, 5.9999999999999998e-02,
       4.0000000000000002e-04, -2.0000000000000001e-04,
       -1.0000000000000000e-02 ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 7.0210000000000002e+02, 0., 3.9839999999999998e+02, 0.,
       7.0170000000000005e+02, 3.0110000000000002e+02, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.5000000000000006e-02, 5.5000000000000000e-02,
       -2.9999999999999997e-04, 2.0000000000000001e-04,
       -8.0000000000000002e-03 ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.9862611250706623e-01, 2.6144030218939449e-03,
       5.2335956242943821e-02, -2.8006608913914437e-03,
       9.9999000246285219e-01, 3.4858675987752704e-03,
       -5.2326319549492961e-02, -3.6276536747424765e-03,
       9.9862345076170755e-01 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -1.1986758083580247e+02, -6.6008214577432792e-02,
       5.6814353369520276e+00 ]
