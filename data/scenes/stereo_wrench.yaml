%YAML:1.0
---
# A wrench lying on a cluttered bench ~420 mm in front of the stereo head (between the two
# cameras, so that both see all of it), tilted, with the
# pliers beside it, under lamp + sunlight (the paper's 355.61 lux level) and an awl over the
# wrench covering 15 % of it. See docs/scene-format.md.
stereo: "../rigs/stereo_800x600.yaml"
objects:
  - name: wrench
    position_mm: [55.0, -5.0, 420.0]
    euler_zyx_deg: [18.0, 22.0, -12.0]
  - name: pliers
    position_mm: [85.0, 95.0, 440.0]
    euler_zyx_deg: [-25.0, 22.0, -12.0]
conditions:
  illumination_level: 5
  noise_sigma: 1.5
  defocus_sigma_px: 0.4
  jpeg_quality: 0
  seed: 7
  occluders:
    - kind: bar
      target_fraction: 0.15
      target_index: 0
      lift_mm: 15.0
