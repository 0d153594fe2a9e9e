%YAML:1.0
---
# A 25 mm tag36h11 (id 0) card 300 mm in front of the 640x480 camera, slightly tilted, under the
# medium lamp (123.11 lux), as in paper B's experiments. See docs/scene-format.md.
camera: "../cameras/mono_640x480.yaml"
objects:
  - name: "tag:tag36h11:0"
    tag_size_mm: 25.0
    position_mm: [12.0, -8.0, 300.0]
    euler_zyx_deg: [8.0, 15.0, -10.0]
conditions:
  illumination_level: 2
  noise_sigma: 1.0
  seed: 3
