# Universal Robots UR5 (CB-series), the maker's published standard DH parameters
# ("DH parameters for calculations of kinematics and dynamics", universal-robots.com):
#   d1 = 89.159, a2 = -425, a3 = -392.25, d4 = 109.15, d5 = 94.65, d6 = 82.3 mm,
#   alpha = 90, 0, 0, 90, -90, 0 deg. Every joint turns +-360 deg.
# The ee frame is the tool flange (tool0): its z axis points out of the flange.
name: ur5
convention: standard
joints:
  - {a_mm: 0,       alpha_deg: 90,  d_mm: 89.159, theta_offset_deg: 0, min_deg: -360, max_deg: 360}
  - {a_mm: -425,    alpha_deg: 0,   d_mm: 0,      theta_offset_deg: 0, min_deg: -360, max_deg: 360}
  - {a_mm: -392.25, alpha_deg: 0,   d_mm: 0,      theta_offset_deg: 0, min_deg: -360, max_deg: 360}
  - {a_mm: 0,       alpha_deg: 90,  d_mm: 109.15, theta_offset_deg: 0, min_deg: -360, max_deg: 360}
  - {a_mm: 0,       alpha_deg: -90, d_mm: 94.65,  theta_offset_deg: 0, min_deg: -360, max_deg: 360}
  - {a_mm: 0,       alpha_deg: 0,   d_mm: 82.3,   theta_offset_deg: 0, min_deg: -360, max_deg: 360}
tool_offset_mm: [0, 0, 0]
