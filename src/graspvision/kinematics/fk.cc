#include "graspvision/kinematics/fk.h"

#include <cmath>

#include "graspvision/core/error.h"

namespace graspvision {
namespace {

// Rotation of joint j by its geometric angle, as a 3x3 matrix (z fast path, else Rodrigues).
Eigen::Matrix3d JointRotation(const RevoluteJoint& j, double q) {
  const double th = q + j.offset_rad;
  if (j.axis_is_z) {
    const double c = std::cos(th), s = std::sin(th);
    Eigen::Matrix3d r;
    r << c, -s, 0, s, c, 0, 0, 0, 1;
    return r;
  }
  return Eigen::AngleAxisd(th, j.axis).toRotationMatrix();
}

// a * [R 0; 0 1] without forming a 4x4 product.
void ApplyRotation(Eigen::Isometry3d* a, const Eigen::Matrix3d& r) { a->linear() = a->linear() * r; }

// fdlibm's kernels (k_sin.c, k_cos.c, FreeBSD msun; Sun Microsystems, freely usable): sin and
// cos of x + y on [-pi/4, pi/4], y the tail of the reduced argument; error < 1 ulp.
double KernelSin(double x, double y) {
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03, S3 = -1.98412698298579493134e-04,
                   S4 = 2.75573137070700676789e-06, S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double z = x * x, w = z * z;
  const double r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
  const double v = z * x;
  return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}

double KernelCos(double x, double y) {
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03, C3 = 2.48015872894767294178e-05,
                   C4 = -2.75573143513906633035e-07, C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double z = x * x, w = z * z;
  const double r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  const double hz = 0.5 * z;
  const double one_minus_hz = 1.0 - hz;
  return one_minus_hz + (((1.0 - one_minus_hz) - hz) + (z * r - x * y));
}

}  // namespace

void SinCos(double angle_rad, double* sin_out, double* cos_out) {
  if (!(std::abs(angle_rad) <= 64.0)) {  // also NaN and inf
    *sin_out = std::sin(angle_rad);
    *cos_out = std::cos(angle_rad);
    return;
  }
  // angle = n pi/2 + (y0 + y1): pi/2 = kPio2Hi (33 bits, so n * kPio2Hi is exact) + kPio2Lo
  // (e_rem_pio2.c's pio2_1, pio2_1t); the rounding constant 1.5 * 2^52 gives n = rint(angle 2/pi).
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079632673412561417e+00, kPio2Lo = 6.07710050650619224932e-11;
  constexpr double kRound = 6755399441055744.0;
  const double fn = (angle_rad * kTwoOverPi + kRound) - kRound;
  const int n = static_cast<int>(fn);
  const double r = angle_rad - fn * kPio2Hi, w = fn * kPio2Lo;
  const double y0 = r - w, y1 = (r - y0) - w;
  const double s = KernelSin(y0, y1), c = KernelCos(y0, y1);
  switch (n & 3) {
    case 0:
      *sin_out = s;
      *cos_out = c;
      break;
    case 1:
      *sin_out = c;
      *cos_out = -s;
      break;
    case 2:
      *sin_out = -s;
      *cos_out = -c;
      break;
    default:
      *sin_out = -c;
      *cos_out = s;
      break;
  }
}

Eigen::Isometry3d JointFrames(const ArmModel& arm, const Eigen::VectorXd& q_rad,
                              std::vector<Eigen::Isometry3d>* base_from_joint) {
  arm.CheckJoints(q_rad);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (base_from_joint) base_from_joint->resize(arm.joints.size());
  for (size_t i = 0; i < arm.joints.size(); ++i) {
    const RevoluteJoint& j = arm.joints[i];
    t = t * j.prev_from_joint;
    ApplyRotation(&t, JointRotation(j, q_rad(static_cast<Eigen::Index>(i))));
    if (base_from_joint) (*base_from_joint)[i] = t;
  }
  return t * arm.last_from_ee;
}

Eigen::Isometry3d ForwardKinematicsIso(const ArmModel& arm, const Eigen::VectorXd& q_rad) {
  return JointFrames(arm, q_rad, nullptr);
}

Rigid3d ForwardKinematics(const ArmModel& arm, const Eigen::VectorXd& q_rad) {
  const Eigen::Isometry3d t = ForwardKinematicsIso(arm, q_rad);
  return Rigid3d(Eigen::Matrix3d(t.linear()), Eigen::Vector3d(t.translation()));
}

Eigen::Matrix<double, 6, Eigen::Dynamic> GeometricJacobian(const ArmModel& arm, const Eigen::VectorXd& q_rad) {
  std::vector<Eigen::Isometry3d> frames;
  const Eigen::Isometry3d ee = JointFrames(arm, q_rad, &frames);
  Eigen::Matrix<double, 6, Eigen::Dynamic> jac(6, arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    // The rotation about the joint's own axis leaves the axis unchanged, so the rotated frame
    // gives the axis line directly.
    const Eigen::Vector3d w = frames[i].linear() * arm.joints[i].axis;
    const Eigen::Vector3d o = frames[i].translation();
    jac.block<3, 1>(0, i) = w.cross(ee.translation() - o);
    jac.block<3, 1>(3, i) = w;
  }
  return jac;
}

ChainFk::Shape ChainFk::ShapeOf(const Eigen::Matrix3d& r) {
  if (r == Eigen::Matrix3d::Identity()) return Shape::kIdentity;
  if (r(0, 0) == 1 && r(0, 1) == 0 && r(0, 2) == 0 && r(1, 0) == 0 && r(2, 0) == 0) return Shape::kAboutX;
  return Shape::kGeneral;
}

void ChainFk::Multiply(Shape shape, const Eigen::Matrix3d& m, Eigen::Matrix3d* r) {
  switch (shape) {
    case Shape::kIdentity:
      return;
    case Shape::kAboutX: {
      const Eigen::Vector3d y = r->col(1), z = r->col(2);
      r->col(1) = m(1, 1) * y + m(2, 1) * z;
      r->col(2) = m(1, 2) * y + m(2, 2) * z;
      return;
    }
    case Shape::kGeneral:
      *r = *r * m;
      return;
  }
}

ChainFk::ChainFk(const ArmModel& arm) {
  joints_.reserve(arm.joints.size());
  for (const RevoluteJoint& j : arm.joints) {
    const Eigen::Matrix3d r = j.prev_from_joint.linear();
    joints_.push_back({ShapeOf(r), r, j.prev_from_joint.translation(), j.axis, j.axis_is_z, j.offset_rad});
  }
  last_from_ee_rotation_ = arm.last_from_ee.linear();
  last_from_ee_shape_ = ShapeOf(last_from_ee_rotation_);
  ee_in_last_mm_ = arm.last_from_ee.translation();
}

void ChainFk::FromCosSin(const double* cos_angle, const double* sin_angle, Eigen::Matrix3d* base_from_ee_rotation,
                         Eigen::Vector3d* ee_in_base_mm) const {
  if (joints_.empty()) {
    *ee_in_base_mm = ee_in_last_mm_;
    *base_from_ee_rotation = last_from_ee_rotation_;
    return;
  }
  // base_from_joint (rotated frame of the last joint applied): starts as joint 1's fixed transform.
  Eigen::Matrix3d r = joints_[0].prev_from_joint_rotation;
  Eigen::Vector3d p = joints_[0].joint_in_prev_mm;
  for (size_t i = 0; i < joints_.size(); ++i) {
    const Joint& j = joints_[i];
    if (i > 0) {
      p += r * j.joint_in_prev_mm;
      Multiply(j.shape, j.prev_from_joint_rotation, &r);
    }
    const double c = cos_angle[i], s = sin_angle[i];
    if (j.axis_is_z) {
      // r * RotZ: mixes the first two columns only.
      const Eigen::Vector3d x = r.col(0);
      r.col(0) = c * x + s * r.col(1);
      r.col(1) = c * r.col(1) - s * x;
    } else {
      // Rodrigues: Rot(a, th) = c I + s [a]x + (1 - c) a a^T.
      const Eigen::Vector3d& a = j.axis;
      Eigen::Matrix3d k;
      k << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
      r = r * (c * Eigen::Matrix3d::Identity() + s * k + (1 - c) * a * a.transpose()).eval();
    }
  }
  *ee_in_base_mm = p + r * ee_in_last_mm_;
  Multiply(last_from_ee_shape_, last_from_ee_rotation_, &r);
  *base_from_ee_rotation = r;
}

Eigen::Isometry3d ChainFk::operator()(const Eigen::VectorXd& q_rad) const {
  GV_CHECK_ARG(q_rad.size() == dof(), "ChainFk: the arm has ", dof(), " joints, got ", q_rad.size());
  GV_CHECK_ARG(q_rad.allFinite(), "ChainFk: joint values must be finite");
  std::vector<double> c(joints_.size()), s(joints_.size());
  for (int i = 0; i < dof(); ++i) SinCos(Angle(i, q_rad(i)), &s[i], &c[i]);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r;
  Eigen::Vector3d p;
  FromCosSin(c.data(), s.data(), &r, &p);
  t.linear() = r;
  t.translation() = p;
  return t;
}

}  // namespace graspvision
