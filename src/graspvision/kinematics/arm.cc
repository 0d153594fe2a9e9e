#include "graspvision/kinematics/arm.h"

#include <cmath>
#include <functional>
#include <limits>
#include <memory>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>
#include <kdl/frames.hpp>
#include <kdl/segment.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <opencv2/core.hpp>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"
#include "graspvision/core/transform.h"

namespace graspvision {
namespace {

Eigen::Isometry3d TransZ(double d) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0, 0, d);
  return t;
}

// RotX(alpha) TransX(a): the two commute (same axis).
Eigen::Isometry3d RotXTransX(double alpha, double a) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(a, 0, 0);
  return t;
}

bool IsPathLike(const std::string& s) { return s.find('/') != std::string::npos || s.find('.') != std::string::npos; }

void CheckRow(const DhRow& r, size_t i) {
  GV_CHECK_ARG(std::isfinite(r.a_mm) && std::isfinite(r.alpha_rad) && std::isfinite(r.d_mm) &&
                   std::isfinite(r.theta_offset_rad) && std::isfinite(r.min_rad) && std::isfinite(r.max_rad),
               "DH row ", i, ": non-finite value");
  GV_CHECK_ARG(r.min_rad <= r.max_rad, "DH row ", i, ": min > max");
}

}  // namespace

Eigen::VectorXd ArmModel::min_rad() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints[i].min_rad;
  return v;
}

Eigen::VectorXd ArmModel::max_rad() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints[i].max_rad;
  return v;
}

bool ArmModel::WithinLimits(const Eigen::VectorXd& q_rad, double tol_rad) const {
  for (int i = 0; i < dof(); ++i)
    if (q_rad(i) < joints[i].min_rad - tol_rad || q_rad(i) > joints[i].max_rad + tol_rad) return false;
  return true;
}

void ArmModel::CheckJoints(const Eigen::VectorXd& q_rad) const {
  GV_CHECK_ARG(q_rad.size() == dof(), "arm '", name, "' has ", dof(), " joints, got ", q_rad.size());
  GV_CHECK_ARG(q_rad.allFinite(), "arm '", name, "': joint values must be finite");
}

ArmModel ArmFromDh(const std::string& name, DhConvention convention, const std::vector<DhRow>& rows,
                   const Eigen::Vector3d& tool_offset_mm) {
  GV_CHECK_ARG(!rows.empty(), "arm '", name, "': empty DH table");
  GV_CHECK_ARG(tool_offset_mm.allFinite(), "arm '", name, "': non-finite tool offset");
  for (size_t i = 0; i < rows.size(); ++i) CheckRow(rows[i], i);
  ArmModel arm;
  arm.name = name;
  arm.source = convention == DhConvention::kStandard ? ArmSource::kDhStandard : ArmSource::kDhModified;
  arm.dh = rows;
  arm.tool_offset_mm = tool_offset_mm;
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity();
  tool.translation() = tool_offset_mm;
  // Split every DH transform at its RotZ(theta): what follows one joint's rotation and precedes the
  // next one's is that joint pair's fixed `prev_from_joint` (TransZ commutes with RotZ).
  for (size_t i = 0; i < rows.size(); ++i) {
    RevoluteJoint j;
    j.name = "joint" + std::to_string(i + 1);
    j.offset_rad = rows[i].theta_offset_rad;
    j.min_rad = rows[i].min_rad;
    j.max_rad = rows[i].max_rad;
    if (convention == DhConvention::kStandard) {
      // RotZ(th_i) [TransZ(d_i) TransX(a_i) RotX(alpha_i)] RotZ(th_{i+1}) ...
      j.prev_from_joint = i == 0 ? Eigen::Isometry3d::Identity()
                                 : TransZ(rows[i - 1].d_mm) * RotXTransX(rows[i - 1].alpha_rad, rows[i - 1].a_mm);
    } else {
      // [TransZ(d_{i-1})] [RotX(alpha_{i-1}) TransX(a_{i-1})] RotZ(th_i) ...
      const double d_prev = i == 0 ? 0.0 : rows[i - 1].d_mm;
      j.prev_from_joint = TransZ(d_prev) * RotXTransX(rows[i].alpha_rad, rows[i].a_mm);
    }
    arm.joints.push_back(j);
  }
  const DhRow& last = rows.back();
  arm.last_from_ee = convention == DhConvention::kStandard
                         ? TransZ(last.d_mm) * RotXTransX(last.alpha_rad, last.a_mm) * tool
                         : TransZ(last.d_mm) * tool;
  return arm;
}

ArmModel LoadDhArmFile(const std::string& path) {
  // OpenCV's YAML reader insists on a "%YAML" first line; arm files are hand-written, so the
  // header is optional and added here when absent.
  std::string text = ReadFile(path);
  if (text.rfind("%YAML", 0) != 0) text = "%YAML:1.0\n" + text;
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw DataError(path + ": not a valid YAML arm file (" + e.err + ")");
  }
  GV_CHECK_DATA(fs.isOpened(), path, ": not a valid YAML arm file");

  const cv::FileNode name_node = fs["name"];
  GV_CHECK_DATA(!name_node.empty(), path, ": missing field 'name'");
  GV_CHECK_DATA(name_node.isString(), path, ": field 'name' must be a string");
  const std::string name = static_cast<std::string>(name_node);

  const cv::FileNode conv_node = fs["convention"];
  GV_CHECK_DATA(!conv_node.empty(), path, ": missing field 'convention'");
  const std::string conv = conv_node.isString() ? static_cast<std::string>(conv_node) : std::string("?");
  DhConvention convention;
  if (conv == "standard") {
    convention = DhConvention::kStandard;
  } else if (conv == "modified") {
    convention = DhConvention::kModified;
  } else {
    throw DataError(path + ": unknown convention '" + conv + "' (expected 'standard' or 'modified')");
  }

  const cv::FileNode joints = fs["joints"];
  GV_CHECK_DATA(!joints.empty(), path, ": missing field 'joints'");
  GV_CHECK_DATA(joints.isSeq() && joints.size() > 0, path, ": field 'joints' must be a non-empty list");

  auto number = [&](const cv::FileNode& node, const std::string& where) {
    GV_CHECK_DATA(!node.empty(), path, ": ", where, ": missing field");
    GV_CHECK_DATA(node.isReal() || node.isInt(), path, ": ", where, ": must be a number");
    const double v = static_cast<double>(node);
    GV_CHECK_DATA(std::isfinite(v), path, ": ", where, ": must be finite, got ",
                  std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf"));
    return v;
  };
  std::vector<DhRow> rows;
  for (size_t i = 0; i < joints.size(); ++i) {
    const cv::FileNode j = joints[static_cast<int>(i)];
    const std::string at = "joints[" + std::to_string(i) + "]";
    GV_CHECK_DATA(j.isMap(), path, ": ", at, ": must be a map of a_mm, alpha_deg, d_mm, ...");
    DhRow r;
    r.a_mm = number(j["a_mm"], at + ".a_mm");
    r.alpha_rad = DegToRad(number(j["alpha_deg"], at + ".alpha_deg"));
    r.d_mm = number(j["d_mm"], at + ".d_mm");
    r.theta_offset_rad = DegToRad(number(j["theta_offset_deg"], at + ".theta_offset_deg"));
    const double min_deg = number(j["min_deg"], at + ".min_deg");
    const double max_deg = number(j["max_deg"], at + ".max_deg");
    GV_CHECK_DATA(min_deg <= max_deg, path, ": ", at, ": min_deg (", min_deg, ") > max_deg (", max_deg, ")");
    r.min_rad = DegToRad(min_deg);
    r.max_rad = DegToRad(max_deg);
    rows.push_back(r);
  }

  Eigen::Vector3d tool = Eigen::Vector3d::Zero();
  const cv::FileNode tool_node = fs["tool_offset_mm"];
  if (!tool_node.empty()) {
    GV_CHECK_DATA(tool_node.isSeq() && tool_node.size() == 3, path, ": tool_offset_mm must be a list of 3 numbers");
    for (int k = 0; k < 3; ++k) tool(k) = number(tool_node[k], "tool_offset_mm[" + std::to_string(k) + "]");
  }
  ArmModel arm = ArmFromDh(name, convention, rows, tool);
  arm.source_path = path;
  return arm;
}

ArmModel LoadUrdfArmFile(const std::string& path, const UrdfChainOptions& options) {
  const std::string xml = ReadFile(path);
  // urdfdom reports parse errors through console_bridge on stderr; library code never prints, the
  // failure is reported by the exception below instead.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  GV_CHECK_DATA(model != nullptr, path, ": not a valid URDF file");
  KDL::Tree tree;
  GV_CHECK_DATA(kdl_parser::treeFromUrdfModel(*model, tree), path, ": kdl_parser could not build a tree");

  std::string base = options.base_link.empty() ? tree.getRootSegment()->first : options.base_link;
  std::string tip = options.tip_link;
  GV_CHECK_DATA(tree.getSegments().count(base) > 0, path, ": no link '", base, "'");
  if (tip.empty()) {
    // The first chain: from the base, always the first child, down to a leaf.
    auto it = tree.getSegments().find(base);
    while (!it->second.children.empty()) it = it->second.children.front();
    tip = it->first;
  }
  GV_CHECK_DATA(tree.getSegments().count(tip) > 0, path, ": no link '", tip, "'");
  KDL::Chain chain;
  GV_CHECK_DATA(tree.getChain(base, tip, chain) && chain.getNrOfSegments() > 0, path, ": no chain from link '", base,
                "' to link '", tip, "'");

  ArmModel arm;
  arm.name = model->getName();
  arm.source_path = path;
  arm.source = ArmSource::kUrdf;
  // Metres -> mm, KDL frames -> Eigen.
  auto to_eigen = [](const KDL::Frame& f) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) t.linear()(r, c) = f.M(r, c);
      t.translation()(r) = f.p(r) * 1000.0;
    }
    return t;
  };
  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();  // fixed transforms since last joint
  for (unsigned s = 0; s < chain.getNrOfSegments(); ++s) {
    const KDL::Segment& seg = chain.getSegment(s);
    const KDL::Joint& kj = seg.getJoint();
    if (kj.getType() == KDL::Joint::Fixed) {
      pending = pending * to_eigen(seg.pose(0.0));
      continue;
    }
    const bool rotational = kj.getType() == KDL::Joint::RotAxis || kj.getType() == KDL::Joint::RotX ||
                            kj.getType() == KDL::Joint::RotY || kj.getType() == KDL::Joint::RotZ;
    GV_CHECK_DATA(rotational, path, ": joint '", kj.getName(), "' is ", kj.getTypeName(),
                  "; only revolute and continuous joints are supported");
    // A rotation about the line through `o` with direction `u` (both in the segment's parent
    // frame): pose(q) = Trans(o) Rot(u, q) Trans(-o) pose(0).
    const Eigen::Vector3d o(kj.JointOrigin().x() * 1000.0, kj.JointOrigin().y() * 1000.0,
                            kj.JointOrigin().z() * 1000.0);
    Eigen::Vector3d u(kj.JointAxis().x(), kj.JointAxis().y(), kj.JointAxis().z());
    GV_CHECK_DATA(u.norm() > 1e-12, path, ": joint '", kj.getName(), "' has a zero axis");
    u.normalize();
    RevoluteJoint j;
    j.name = kj.getName();
    Eigen::Isometry3d to_o = Eigen::Isometry3d::Identity();
    to_o.translation() = o;
    j.prev_from_joint = pending * to_o;
    j.axis = u;
    j.axis_is_z = (u - Eigen::Vector3d::UnitZ()).norm() < 1e-15;
    const urdf::JointConstSharedPtr uj = model->getJoint(kj.getName());
    if (uj && uj->type == urdf::Joint::REVOLUTE && uj->limits) {
      j.min_rad = uj->limits->lower;
      j.max_rad = uj->limits->upper;
      GV_CHECK_DATA(std::isfinite(j.min_rad) && std::isfinite(j.max_rad) && j.min_rad <= j.max_rad, path, ": joint '",
                    j.name, "': bad limits");
    }
    arm.joints.push_back(j);
    pending = to_o.inverse() * to_eigen(seg.pose(0.0));
  }
  GV_CHECK_DATA(!arm.joints.empty(), path, ": the chain from '", base, "' to '", tip, "' has no moving joint");
  arm.last_from_ee = pending;
  arm.urdf_chain = chain;
  return arm;
}

std::string ResolveArmPath(const std::string& path_or_name) {
  if (FileExists(path_or_name)) return path_or_name;
  if (!IsPathLike(path_or_name) && !path_or_name.empty()) {
    for (const char* ext : {".yaml", ".urdf"}) {
      const std::string p = DataDir() + "/arms/" + path_or_name + ext;
      if (FileExists(p)) return p;
    }
  }
  throw DataError(path_or_name + ": no such arm file or embedded arm (embedded: paper_5dof, ur5 in " + DataDir() +
                  "/arms)");
}

ArmModel LoadArm(const std::string& path_or_name, const UrdfChainOptions& urdf) {
  const std::string path = ResolveArmPath(path_or_name);
  const bool is_urdf = path.size() >= 5 && path.compare(path.size() - 5, 5, ".urdf") == 0;
  return is_urdf ? LoadUrdfArmFile(path, urdf) : LoadDhArmFile(path);
}

KDL::Chain ToKdlChain(const ArmModel& arm, double metres_per_mm) {
  GV_CHECK_ARG(metres_per_mm > 0, "ToKdlChain: scale must be positive");
  const double s = metres_per_mm;
  KDL::Chain chain;
  if (arm.source == ArmSource::kUrdf) {
    for (unsigned i = 0; i < arm.urdf_chain.getNrOfSegments(); ++i) {
      const KDL::Segment& seg = arm.urdf_chain.getSegment(i);
      const KDL::Joint& j = seg.getJoint();
      const double k = s * 1000.0;  // the parsed chain is in metres
      KDL::Joint scaled = j.getType() == KDL::Joint::RotAxis
                              ? KDL::Joint(j.getName(), j.JointOrigin() * k, j.JointAxis(), KDL::Joint::RotAxis)
                              : j;
      KDL::Frame tip = seg.getFrameToTip();
      tip.p = tip.p * k;
      chain.addSegment(KDL::Segment(seg.getName(), scaled, tip));
    }
    return chain;
  }
  const int n = static_cast<int>(arm.dh.size());
  // KDL::Segment stores f_tip relative to joint.pose(0), which includes the joint offset; handing
  // it the segment's pose at q = 0, RotZ(offset) * tip, makes pose(q) = RotZ(q + offset) * tip.
  auto AtZero = [](double offset, const KDL::Frame& tip) { return KDL::Frame(KDL::Rotation::RotZ(offset)) * tip; };
  auto ee_tool =
      KDL::Frame(KDL::Vector(arm.tool_offset_mm.x() * s, arm.tool_offset_mm.y() * s, arm.tool_offset_mm.z() * s));
  if (arm.source == ArmSource::kDhStandard) {
    for (int i = 0; i < n; ++i) {
      const DhRow& r = arm.dh[i];
      chain.addSegment(
          KDL::Segment(KDL::Joint(KDL::Joint::RotZ, 1.0, r.theta_offset_rad),
                       AtZero(r.theta_offset_rad, KDL::Frame::DH(r.a_mm * s, r.alpha_rad, r.d_mm * s, 0.0))));
    }
  } else {
    // Craig: RotX(a_{i-1}) TransX(a_{i-1}) RotZ(th_i) TransZ(d_i). KDL puts a segment's joint
    // first, so each segment carries the *next* row's RotX/TransX and its own TransZ(d) is moved
    // in front of the next RotZ — legal because TransZ(d_i) commutes with RotZ(th_i). Row 1's
    // fixed part becomes a jointless first segment; offsets stay with their joints.
    const DhRow& r0 = arm.dh[0];
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                  KDL::Frame::DH_Craig1989(r0.a_mm * s, r0.alpha_rad, r0.d_mm * s, 0.0)));
    for (int i = 0; i < n; ++i) {
      const bool last = i + 1 == n;
      const double a = last ? 0.0 : arm.dh[i + 1].a_mm * s;
      const double alpha = last ? 0.0 : arm.dh[i + 1].alpha_rad;
      const double d = last ? 0.0 : arm.dh[i + 1].d_mm * s;
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ, 1.0, arm.dh[i].theta_offset_rad),
                                    AtZero(arm.dh[i].theta_offset_rad, KDL::Frame::DH_Craig1989(a, alpha, d, 0.0))));
    }
  }
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), ee_tool));
  return chain;
}

}  // namespace graspvision
