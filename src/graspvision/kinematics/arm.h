// Serial robot arms: Denavit-Hartenberg (standard or modified) YAML files and URDF files.
//
// Every arm, however it was described, is held as one chain of revolute joints (method B, step 5
// of METHOD.md):
//     base_from_ee(q) = P_1 * Rot(axis_1, q_1 + offset_1) * P_2 * ... * Rot(axis_n, ...) * last_from_ee
// where P_i (`prev_from_joint`) is the fixed transform from the previous joint's rotated frame (the
// base for i = 1) to joint i's frame at zero rotation, and `axis_i` is the rotation axis in joint
// i's frame (z for DH arms). A user's joint value q_i is what the arm's controller reads; the DH
// angle is theta_i = q_i + theta_offset_i. Lengths in millimetres, angles in radians (degrees only
// in files and on the command line).
//
// DH conventions (one row per joint):
//   standard  link i: T = RotZ(theta_i) TransZ(d_i) TransX(a_i) RotX(alpha_i); frame i is the
//             frame after row i; joint i rotates about z_{i-1}.
//   modified  (Craig 1989): T = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i); the
//             row of joint i carries a_{i-1} / alpha_{i-1} in its `a_mm` / `alpha_deg` fields;
//             joint i rotates about z_i.
// The end effector (tool, "ee") frame is the last DH frame n translated by `tool_offset_mm`
// (expressed in frame n), same orientation. Its z axis is the gripper's approach direction for
// arms whose last joint rolls the gripper (both shipped arms). File format: docs/arm-format.md.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>

namespace graspvision {

enum class DhConvention { kStandard, kModified };

// One row of a DH table, in the units of the library (mm, radians). For kModified, a_mm and
// alpha_rad are a_{i-1} and alpha_{i-1} (Craig's table layout).
struct DhRow {
  double a_mm = 0.0;
  double alpha_rad = 0.0;
  double d_mm = 0.0;
  double theta_offset_rad = 0.0;
  double min_rad = -3.14159265358979323846;
  double max_rad = 3.14159265358979323846;
};

struct RevoluteJoint {
  std::string name;
  // Previous joint's rotated frame (the base for joint 1) -> this joint's frame at zero rotation.
  Eigen::Isometry3d prev_from_joint = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit, in this joint's frame
  double offset_rad = 0.0;                          // geometric angle = q + offset
  double min_rad = -3.14159265358979323846;         // limits on q (not on q + offset)
  double max_rad = 3.14159265358979323846;
  bool axis_is_z = true;  // fast path of FK: rotation about z needs no Rodrigues formula
};

enum class ArmSource { kDhStandard, kDhModified, kUrdf };

struct ArmModel {
  std::string name;
  std::string source_path;  // the file it was read from ("" when built in code)
  ArmSource source = ArmSource::kDhModified;
  std::vector<DhRow> dh;                                     // the table as read; empty for URDF arms
  Eigen::Vector3d tool_offset_mm = Eigen::Vector3d::Zero();  // in the last DH frame (DH arms)
  std::vector<RevoluteJoint> joints;
  Eigen::Isometry3d last_from_ee = Eigen::Isometry3d::Identity();  // last rotated joint frame -> ee
  KDL::Chain urdf_chain;  // the chain kdl_parser produced, metres (URDF arms only)

  int dof() const { return static_cast<int>(joints.size()); }
  Eigen::VectorXd min_rad() const;
  Eigen::VectorXd max_rad() const;
  // True when every q_i is within [min_i - tol, max_i + tol].
  bool WithinLimits(const Eigen::VectorXd& q_rad, double tol_rad = 1e-9) const;
  // Throws InvalidArgument unless q has dof() entries, all finite ("arm 'ur5' has 6 joints, got 5").
  void CheckJoints(const Eigen::VectorXd& q_rad) const;
};

// Builds the joint chain of a DH table. Throws InvalidArgument for an empty table, non-finite
// values or min > max.
ArmModel ArmFromDh(const std::string& name, DhConvention convention, const std::vector<DhRow>& rows,
                   const Eigen::Vector3d& tool_offset_mm = Eigen::Vector3d::Zero());

struct UrdfChainOptions {
  std::string base_link;  // "" = the tree's root link
  std::string tip_link;   // "" = follow the first child from the base to a leaf ("the first chain")
};

// Reads a YAML DH arm file (docs/arm-format.md). Throws DataError naming the file, the joint
// index (0-based, as in `joints[2]`) and the field: missing, not a number, non-finite, min > max,
// unknown convention.
ArmModel LoadDhArmFile(const std::string& path);
// Reads a URDF file through urdfdom + kdl_parser and extracts the base..tip chain. Revolute and
// continuous joints are supported (continuous: limits [-pi, pi]); fixed joints are folded into the
// next joint's transform; a prismatic or floating joint in the chain throws DataError. Lengths
// are converted from metres to millimetres.
ArmModel LoadUrdfArmFile(const std::string& path, const UrdfChainOptions& options = {});

// `path_or_name`: an existing file (".urdf" read as URDF, anything else as DH YAML), or the name
// of an embedded arm (`paper_5dof`, `ur5`) resolved as DataDir()/arms/<name>.yaml|.urdf.
// Throws DataError when neither exists.
ArmModel LoadArm(const std::string& path_or_name, const UrdfChainOptions& urdf = {});
std::string ResolveArmPath(const std::string& path_or_name);

// The same arm as a KDL chain, lengths multiplied by `metres_per_mm` (1 keeps millimetres, 1e-3
// gives metres for KDL's solvers whose default weights assume metres). DH arms are built from
// their table with KDL::Frame::DH / KDL::Frame::DH_Craig1989 (an independent path to the same
// transform, used as the reference in tests); URDF arms return the parsed chain (scaled).
// Joint offsets become KDL joint offsets, so KDL and graspvision take the same q.
KDL::Chain ToKdlChain(const ArmModel& arm, double metres_per_mm = 1.0);

}  // namespace graspvision
