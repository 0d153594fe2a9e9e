%YAML:1.0
---
# The wrench's library reference (paper A, 3.2): frontal, under the third illumination level
# (strong lamp, no sunlight), on a plain grey backdrop. `graspvision library add` finds its key
# points from the two coloured markers. See docs/scene-format.md.
camera: "../cameras/reference_600x160.yaml"
background: "../backdrops/plain_grey.png"
objects:
  - name: "wrench"
    position_mm: [0.0, 0.0, 500.0]
    euler_zyx_deg: [0.0, 0.0, 0.0]
conditions:
  illumination_level: 3
  noise_sigma: 0.0
  seed: 7
