# The 5-DOF arm of paper B (Feng, Liu, Wang, Zeng), Table 3: modified (Craig) DH parameters.
# Joint 1 yaws the base, joints 2-4 pitch in one vertical plane, joint 5 rolls the gripper.
# Rows hold (a_{i-1}, alpha_{i-1}, d_i) as in the paper's table. At q = 0 the arm reaches
# horizontally along base x (shoulder axis 103 mm out, links 129 + 129 mm) and the gripper points
# straight down, its tip 171 mm below the wrist axis: ee at (361, 0, -171) mm.
# Joint limits are NOT in the paper; these are chosen, not measured: base and roll +-180 deg,
# shoulder -180..45 deg (negative lifts the upper arm; 45 deg below horizontal at most), elbow
# and wrist pitch +-150 deg (a 300-degree servo range).
name: paper_5dof
convention: modified
joints:
  - {a_mm: 0,   alpha_deg: 0,   d_mm: 0,   theta_offset_deg: 0, min_deg: -180, max_deg: 180}
  - {a_mm: 103, alpha_deg: -90, d_mm: 0,   theta_offset_deg: 0, min_deg: -180, max_deg: 45}
  - {a_mm: 129, alpha_deg: 0,   d_mm: 0,   theta_offset_deg: 0, min_deg: -150, max_deg: 150}
  - {a_mm: 129, alpha_deg: 0,   d_mm: 0,   theta_offset_deg: 0, min_deg: -150, max_deg: 150}
  - {a_mm: 0,   alpha_deg: -90, d_mm: 171, theta_offset_deg: 0, min_deg: -180, max_deg: 180}
tool_offset_mm: [0, 0, 0]
source: "Feng et al., Table 3 (METHOD.md B.5); limits chosen by graspvision"
