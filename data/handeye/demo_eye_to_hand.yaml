%YAML:1.0
---
# An eye-to-hand calibration for the demo: the 640x480 camera of data/scenes/mono_tag.yaml fixed
# above the paper's 5-DOF arm, looking down at its workspace, so that the scene's tag lies at
# (240, 60, 40) mm in the arm's base frame. Same format as `graspvision calibrate handeye` writes.
setup: eye-to-hand
base_from_cam: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 0.263117405792, -0.892142778093, 0.367219953524, 119.539462849, -0.964763821238, -0.243311666753, 0.100150896416, 39.5854035962, 0, -0.380631969649, -0.924726610237, 314.372927314, 0, 0, 0, 1 ]
