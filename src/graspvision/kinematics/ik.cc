#include "graspvision/kinematics/ik.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include <Eigen/Cholesky>

#include "graspvision/core/error.h"
#include "graspvision/kinematics/fk.h"

namespace graspvision {
namespace {

constexpr double kTwoPi = 2.0 * kPi;

double Wrap(double a) {
  // Fast paths, what the remainder below returns: quotient 0, or +-1 for |a| in [pi, 9] where
  // a -+ 2 pi is exact (Sterbenz) and the quotient cannot round to 2 (9 < 3 pi).
  if (a > -kPi && a <= kPi) return a;
  if (a > kPi && a < 9.0) return a - kTwoPi;
  if (a <= -kPi && a > -9.0) return a + kTwoPi;
  a = std::remainder(a, kTwoPi);  // [-pi, pi]
  return a <= -kPi ? a + kTwoPi : a;
}

// x turned by the angle whose cosine and sine are c and s.
Eigen::Vector2d Rot2(double c, double s, const Eigen::Vector2d& x) {
  return Eigen::Vector2d(c * x.x() - s * x.y(), s * x.x() + c * x.y());
}

// x rotated about the unit `axis` by the angle whose cosine and sine are c and s (Rodrigues;
// s -> -s gives the inverse rotation). What AngleAxisd(angle, axis) * x computes.
inline Eigen::Vector3d RotateAbout(const Eigen::Vector3d& axis, double c, double s, const Eigen::Vector3d& x) {
  const double k = (1.0 - c) * axis.dot(x);
  return Eigen::Vector3d(c * x.x() + s * (axis.y() * x.z() - axis.z() * x.y()) + k * axis.x(),
                         c * x.y() + s * (axis.z() * x.x() - axis.x() * x.z()) + k * axis.y(),
                         c * x.z() + s * (axis.x() * x.y() - axis.y() * x.x()) + k * axis.z());
}

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Angle of the rotation a^T b, accurate near 0 (atan2 of sine and cosine, not acos of the trace).
// Below 1e-4 rad, atan(t) = t - t^3/3 + t^5/5 - ...: the first two terms are exact to a relative
// t^4/5 < 2e-17, under double rounding, and skip the atan2 call (an FK check of an exact IK
// candidate lands there).
double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d r = a.transpose() * b;
  const Eigen::Vector3d s(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  const double sin_angle = 0.5 * s.norm(), cos_angle = 0.5 * (r.trace() - 1.0);
  if (cos_angle > 0 && sin_angle < 1e-4 * cos_angle) {
    const double t = sin_angle / cos_angle;
    return t - t * t * t / 3.0;
  }
  return std::atan2(sin_angle, cos_angle);
}

// Rotation vector (axis * angle) of r.
Eigen::Vector3d RotationVector(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

// The value equal to q modulo 2 pi that lies within [lo, hi] and is closest to `near`; when no
// such value exists, the one closest to `near` (the caller flags it out of limits).
double Representative(double q, double near, double lo, double hi) {
  const double base = near + Wrap(q - near);  // closest to `near`
  double best = base;
  bool best_in = base >= lo - 1e-12 && base <= hi + 1e-12;
  double best_dist = 0.0;
  for (int k = 1; k <= 3 && !best_in; ++k) {
    for (double cand : {base + k * kTwoPi, base - k * kTwoPi}) {
      if (cand >= lo - 1e-12 && cand <= hi + 1e-12 && (!best_in || std::abs(cand - near) < best_dist)) {
        best = cand;
        best_in = true;
        best_dist = std::abs(cand - near);
      }
    }
  }
  return best;
}

Eigen::Vector3d RHat(const Eigen::Vector3d& p) {
  const Eigen::Vector3d h(p.x(), p.y(), 0.0);
  return h.norm() > 1e-9 ? Eigen::Vector3d(h.normalized()) : Eigen::Vector3d::UnitX();
}

}  // namespace

const char* IkFailureName(IkFailure failure) {
  switch (failure) {
    case IkFailure::kNone:
      return "none";
    case IkFailure::kOutOfReach:
      return "out_of_reach";
    case IkFailure::kJointLimits:
      return "joint_limits";
    case IkFailure::kOrientationNotAchievable:
      return "orientation_not_achievable";
    case IkFailure::kNoConvergence:
      return "no_convergence";
  }
  return "unknown";
}

void NumericIkOptions::Check() const {
  GV_CHECK_ARG(max_iterations > 0, "NumericIkOptions: max_iterations must be > 0, got ", max_iterations);
  GV_CHECK_ARG(restarts >= 0, "NumericIkOptions: restarts must be >= 0, got ", restarts);
  GV_CHECK_ARG(max_solutions > 0, "NumericIkOptions: max_solutions must be > 0, got ", max_solutions);
  GV_CHECK_ARG(orientation_weight_mm_per_rad > 0 && std::isfinite(orientation_weight_mm_per_rad),
               "NumericIkOptions: orientation_weight_mm_per_rad must be positive");
}

void IkOptions::Check() const {
  GV_CHECK_ARG(position_tolerance_mm > 0 && std::isfinite(position_tolerance_mm),
               "IkOptions: position_tolerance_mm must be positive");
  GV_CHECK_ARG(orientation_tolerance_rad > 0 && std::isfinite(orientation_tolerance_rad),
               "IkOptions: orientation_tolerance_rad must be positive");
  GV_CHECK_ARG(std::isfinite(preferred_pitch_rad), "IkOptions: preferred_pitch_rad must be finite");
  GV_CHECK_ARG(pitch_step_rad > 0 && pitch_step_rad <= kPi / 4, "IkOptions: pitch_step_rad must be in (0, pi/4]");
  GV_CHECK_ARG(std::isfinite(position_only_roll_rad), "IkOptions: position_only_roll_rad must be finite");
  numeric.Check();
}

Eigen::Matrix3d RotationFromPitchRoll(const Eigen::Vector3d& p_in_base_mm, double pitch_rad, double roll_rad) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d r_hat = RHat(p_in_base_mm);
  const Eigen::Vector3d a = std::cos(pitch_rad) * r_hat + std::sin(pitch_rad) * up;
  const Eigen::Vector3d x_ref = -std::sin(pitch_rad) * r_hat + std::cos(pitch_rad) * up;
  const Eigen::Vector3d x = std::cos(roll_rad) * x_ref + std::sin(roll_rad) * a.cross(x_ref);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = a.cross(x);
  r.col(2) = a;
  return r;
}

double PitchOfApproach(const Eigen::Vector3d& p_in_base_mm, const Eigen::Vector3d& approach_in_base) {
  return std::atan2(approach_in_base.z(), approach_in_base.dot(RHat(p_in_base_mm)));
}

void PitchRollFromRotation(const Eigen::Vector3d& p_in_base_mm, const Eigen::Matrix3d& base_from_ee_rotation,
                           double* pitch_rad, double* roll_rad) {
  const Eigen::Vector3d a = base_from_ee_rotation.col(2);
  const Eigen::Vector3d x = base_from_ee_rotation.col(0);
  const Eigen::Vector3d r_hat = RHat(p_in_base_mm);
  const double pitch = PitchOfApproach(p_in_base_mm, a);
  const Eigen::Vector3d x_ref = -std::sin(pitch) * r_hat + std::cos(pitch) * Eigen::Vector3d::UnitZ();
  if (pitch_rad) *pitch_rad = pitch;
  if (roll_rad) *roll_rad = std::atan2(x.dot(a.cross(x_ref)), x.dot(x_ref));
}

IkTarget IkTarget::Pose(const Rigid3d& base_from_ee) {
  IkTarget t;
  t.p_in_base_mm = base_from_ee.translation_mm();
  t.has_orientation = true;
  t.base_from_ee_rotation = base_from_ee.rotation_matrix();
  return t;
}

IkTarget IkTarget::PitchRoll(const Eigen::Vector3d& p_in_base_mm, double pitch_rad, double roll_rad) {
  IkTarget t;
  t.p_in_base_mm = p_in_base_mm;
  t.has_orientation = true;
  t.base_from_ee_rotation = RotationFromPitchRoll(p_in_base_mm, pitch_rad, roll_rad);
  return t;
}

IkTarget IkTarget::PositionOnly(const Eigen::Vector3d& p_in_base_mm) {
  IkTarget t;
  t.p_in_base_mm = p_in_base_mm;
  return t;
}

IkSolver::IkSolver(const ArmModel& arm, const IkOptions& options)
    : arm_(arm), options_(options), chain_fk_(arm_), zero_rad_(Eigen::VectorXd::Zero(arm_.dof())) {
  options_.Check();
  // asin is increasing on [0, 1] and never exceeds pi/2.
  sin_orientation_tolerance_ = options_.orientation_tolerance_rad < kPi / 2
                                   ? std::sin(options_.orientation_tolerance_rad)
                                   : std::numeric_limits<double>::infinity();
  GV_CHECK_ARG(arm_.dof() > 0, "IkSolver: arm '", arm_.name, "' has no joints");
  std::vector<Eigen::Isometry3d> frames;
  const Eigen::Isometry3d ee0 = JointFrames(arm_, Eigen::VectorXd::Zero(arm_.dof()), &frames);
  reach_bound_mm_ = arm_.last_from_ee.translation().norm();
  for (int i = 1; i < arm_.dof(); ++i) reach_bound_mm_ += arm_.joints[i].prev_from_joint.translation().norm();

  // Family test on the axes FK gives at q = 0 (see ik.h). Tolerances: 1e-9 rad on angles,
  // 1e-9 of the arm's size on lengths (exact tables pass, a 0.01 mm offset does not).
  Family& f = family_;
  const double len_tol = 1e-9 * std::max(1.0, reach_bound_mm_);
  auto fail = [&](const std::string& why) { f.why_not = why; };
  if (arm_.dof() != 5) {
    fail("the closed form needs 5 joints, the arm has " + std::to_string(arm_.dof()));
  } else {
    Eigen::Vector3d w[5], q[5];
    for (int i = 0; i < 5; ++i) {
      w[i] = (frames[i].linear() * arm_.joints[i].axis).normalized();
      q[i] = frames[i].translation();
    }
    const Eigen::Vector3d p0 = ee0.translation();
    if (std::abs(w[0].dot(w[1])) > 1e-9) {
      fail("axis 2 is not perpendicular to axis 1");
    } else if (w[1].cross(w[2]).norm() > 1e-9 || w[1].cross(w[3]).norm() > 1e-9) {
      fail("axes 2, 3, 4 are not parallel");
    } else if (std::abs(w[4].dot(w[1])) > 1e-9) {
      fail("axis 5 is not perpendicular to the pitch axes");
    } else if (std::abs(w[1].dot(p0 - q[0])) > len_tol) {
      fail("the pitch plane does not contain axis 1 (lateral offset)");
    } else if ((p0 - q[4]).cross(w[4]).norm() > len_tol) {
      fail("the ee origin is not on the roll axis (joint 5)");
    } else {
      f.w1 = w[0];
      f.w2 = w[1];
      f.w5 = w[4];
      f.sign3 = w[2].dot(w[1]) > 0 ? 1.0 : -1.0;
      f.sign4 = w[3].dot(w[1]) > 0 ? 1.0 : -1.0;
      f.q1 = q[0];
      f.u = f.w2.cross(f.w1).normalized();
      f.v = f.w2.cross(f.u);
      auto planar = [&](const Eigen::Vector3d& x) { return Eigen::Vector2d(f.u.dot(x - f.q1), f.v.dot(x - f.q1)); };
      f.q2 = planar(q[1]);
      f.q3 = planar(q[2]);
      f.q4 = planar(q[3]);
      f.tool = planar(p0) - f.q4;
      f.l1 = (f.q3 - f.q2).norm();
      f.l2 = (f.q4 - f.q3).norm();
      f.c1_angle = std::atan2(f.q3.y() - f.q2.y(), f.q3.x() - f.q2.x());
      f.c2_angle = std::atan2(f.q4.y() - f.q3.y(), f.q4.x() - f.q3.x());
      f.r0 = ee0.linear();
      if (f.l1 <= len_tol || f.l2 <= len_tol) {
        fail("a link between the pitch axes has zero length");
      } else {
        f.valid = true;
        w5_in_ee_ = f.r0.transpose() * f.w5;
        w2_in_ee_ = f.r0.transpose() * f.w2;
        const double turn = f.c1_angle - f.c2_angle;
        c2_aligned_ = Rot2(std::cos(turn), std::sin(turn), f.q4 - f.q3);
      }
    }
  }
  if (options_.solver == IkSolverKind::kClosedForm)
    GV_CHECK_ARG(f.valid, "arm '", arm_.name, "' is not a yaw-pitch-pitch-pitch-roll arm: ", f.why_not);
}

void IkSolver::Finish(const IkTarget& target, const Eigen::VectorXd& current, IkSolution* s) const {
  for (int i = 0; i < arm_.dof(); ++i)
    s->joints_rad(i) = Representative(s->joints_rad(i), current(i), arm_.joints[i].min_rad, arm_.joints[i].max_rad);
  const Eigen::Isometry3d t = ForwardKinematicsIso(arm_, s->joints_rad);
  s->position_error_mm = (t.translation() - target.p_in_base_mm).norm();
  s->orientation_error_rad = target.has_orientation ? RotationAngle(t.linear(), target.base_from_ee_rotation) : 0.0;
  s->within_limits = arm_.WithinLimits(s->joints_rad);
  s->distance_rad = (s->joints_rad - current).norm();
}

struct IkSolver::Candidate {
  Eigen::Matrix<double, 5, 1> q;
  const char* branch = "";
  double position_error_mm = 0.0, orientation_error_rad = 0.0, distance_rad = 0.0;
  bool within_limits = false;
};

IkFailure IkSolver::ClosedForm(const Eigen::Vector3d& p, const Eigen::Matrix3d& r, const Eigen::VectorXd& current,
                               Candidate* out, int* count) const {
  // Every rotation below is applied through its cosine and sine (RotateAbout, Rot2), which come
  // from the vectors the angles are measured between, so that the only transcendental calls are
  // the atan2/acos that give joint values: 1 + 3 per base branch + 1 per candidate.
  *count = 0;
  const Family& f = family_;
  const Eigen::Vector3d d = p - f.q1;
  const Eigen::Vector3d d_perp = d - d.dot(f.w1) * f.w1;
  // The roll axis wanted in the base frame: FK's rotation is R = Rot1 Rot2..4 Rot5 R0 and Rot5
  // keeps w5, so the world roll axis is R R0^T w5.
  const Eigen::Vector3d w = r * w5_in_ee_;
  // Yaw that turns u towards x (x perpendicular to w1), with its cosine and sine.
  double yaw = 0, cos_yaw = 1, sin_yaw = 0;
  auto yaw_towards = [&](const Eigen::Vector3d& x) {
    const double y_part = f.w1.dot(f.u.cross(x)), x_part = f.u.dot(x);
    const double h = std::sqrt(x_part * x_part + y_part * y_part);
    yaw = std::atan2(y_part, x_part);
    cos_yaw = x_part / h;
    sin_yaw = y_part / h;
  };
  if (d_perp.norm() > 1e-9) {
    yaw_towards(d_perp);
  } else {
    // On the base axis the position leaves the yaw free: the approach direction fixes it, or
    // (straight up/down) the current yaw is kept.
    const Eigen::Vector3d w_perp = w - w.dot(f.w1) * f.w1;
    if (w_perp.norm() > 1e-9) {
      yaw_towards(w_perp);
    } else {
      yaw = current(0);
      SinCos(yaw, &sin_yaw, &cos_yaw);
    }
  }
  // A 5-DOF arm of this family can only point its roll axis within the yawed pitch plane:
  // asin(|w . n|) is the out-of-plane angle.
  const Eigen::Vector3d n = RotateAbout(f.w1, cos_yaw, sin_yaw, f.w2);
  if (std::abs(w.dot(n)) > sin_orientation_tolerance_) return IkFailure::kOrientationNotAchievable;

  const Eigen::Vector2d c1 = f.q3 - f.q2;
  const double l1l2 = 2.0 * f.l1 * f.l2;
  const Eigen::Vector3d r_w2 = r * w2_in_ee_;  // the pitch axis carried by the wanted rotation
  for (int b = 0; b < 2; ++b) {
    const double yaw_b = b == 0 ? yaw : Wrap(yaw + kPi);
    const double c_yaw = b == 0 ? cos_yaw : -cos_yaw, s_yaw = b == 0 ? sin_yaw : -sin_yaw;
    // Undo the yaw: Rot1^T x.
    const Eigen::Vector3d p_local = RotateAbout(f.w1, c_yaw, -s_yaw, d);  // target, q1 origin
    const Eigen::Vector3d w_local = RotateAbout(f.w1, c_yaw, -s_yaw, w);
    // Pitch sum: the signed angle about w2 that turns w5 onto the wanted roll axis.
    const double phi_sin = f.w2.dot(f.w5.cross(w_local)), phi_cos = f.w5.dot(w_local);
    const double phi_h = std::sqrt(phi_sin * phi_sin + phi_cos * phi_cos);  // ~1: w_local is in the plane
    const double c_phi = phi_h > 0 ? phi_cos / phi_h : 1.0, s_phi = phi_h > 0 ? phi_sin / phi_h : 0.0;
    const Eigen::Vector2d p2(f.u.dot(p_local), f.v.dot(p_local));
    // Wrist point: the target moved back along the (pitched) last link.
    const Eigen::Vector2d wrist = p2 - Rot2(c_phi, s_phi, f.tool);
    const Eigen::Vector2d wr = wrist - f.q2;
    double k = (wr.squaredNorm() - f.l1 * f.l1 - f.l2 * f.l2) / l1l2;  // law of cosines
    if (k > 1.0 + 1e-10 || k < -1.0 - 1e-10) continue;
    k = std::clamp(k, -1.0, 1.0);
    const double phi = std::atan2(phi_sin, phi_cos);
    const double elbow = std::acos(k), sin_elbow = std::sqrt(std::max(0.0, 1.0 - k * k));
    // Roll: what remains of R after the yaw and the pitch sum is a rotation about w5, which
    // turns w2 into e = (Rot1 Rot_phi)^T R R0^T w2.
    const Eigen::Vector3d e = RotateAbout(f.w2, c_phi, -s_phi, RotateAbout(f.w1, c_yaw, -s_yaw, r_w2));
    const double q5 = std::atan2(f.w5.dot(f.w2.cross(e)), f.w2.dot(e));
    for (int sgn = 1; sgn >= -1; sgn -= 2) {
      if (sgn < 0 && elbow < 1e-12) break;  // stretched or folded: one solution, not two
      const double beta3 = sgn * elbow + f.c1_angle - f.c2_angle;
      // q4 - q2 at beta3: c1 + Rot(beta3) c2 = c1 + Rot(sgn elbow) c2_aligned.
      const Eigen::Vector2d vv = c1 + Rot2(k, sgn * sin_elbow, c2_aligned_);
      // The shoulder turns vv onto the wrist direction: beta2 = angle(wr) - angle(vv).
      const double b2_cos = vv.dot(wr), b2_sin = Cross2(vv, wr);
      const double beta2 = std::atan2(b2_sin, b2_cos);
      const double beta4 = phi - beta2 - beta3;
      Candidate& s = out[(*count)++];
      s.q << yaw_b, Wrap(beta2), Wrap(f.sign3 * beta3), Wrap(f.sign4 * beta4), q5;
      // Elbow above or below the shoulder-wrist line, in world height (-v is up); elbow_pt is
      // Rot(beta2) c1 scaled by |vv| |wr| > 0, which leaves the sign of the cross product alone.
      const Eigen::Vector2d elbow_pt = Rot2(b2_cos, b2_sin, c1);
      const Eigen::Vector2d sw(wr.x(), -wr.y()), se(elbow_pt.x(), -elbow_pt.y());
      const bool up = Cross2(sw, se) * (sw.x() >= 0 ? 1.0 : -1.0) > 0;
      static const char* const kNames[2][2] = {{"base front, elbow down", "base front, elbow up"},
                                               {"base back, elbow down", "base back, elbow up"}};
      s.branch = kNames[b][up ? 1 : 0];
    }
  }
  return *count > 0 ? IkFailure::kNone : IkFailure::kOutOfReach;
}

void IkSolver::CheckCandidates(const IkTarget& target, const Eigen::VectorXd& current, Candidate* cands,
                               int count) const {
  double cos_q[kMaxCandidates][5], sin_q[kMaxCandidates][5];
  for (int k = 0; k < count; ++k) {
    Candidate& s = cands[k];
    for (int i = 0; i < 5; ++i) {
      const RevoluteJoint& j = arm_.joints[i];
      s.q(i) = Representative(s.q(i), current(i), j.min_rad, j.max_rad);
      // Both elbows of a base branch share q1 and q5: the same value gives the same sin/cos.
      int same = -1;
      for (int o = 0; o < k && same < 0; ++o)
        if (cands[o].q(i) == s.q(i)) same = o;
      if (same >= 0) {
        cos_q[k][i] = cos_q[same][i];
        sin_q[k][i] = sin_q[same][i];
      } else {
        SinCos(chain_fk_.Angle(i, s.q(i)), &sin_q[k][i], &cos_q[k][i]);
      }
    }
    Eigen::Matrix3d base_from_ee_rotation;
    Eigen::Vector3d ee_in_base_mm;
    chain_fk_.FromCosSin(cos_q[k], sin_q[k], &base_from_ee_rotation, &ee_in_base_mm);
    s.position_error_mm = (ee_in_base_mm - target.p_in_base_mm).norm();
    s.orientation_error_rad =
        target.has_orientation ? RotationAngle(base_from_ee_rotation, target.base_from_ee_rotation) : 0.0;
    s.within_limits = true;
    for (int i = 0; i < 5; ++i)  // ArmModel::WithinLimits' test and tolerance
      s.within_limits =
          s.within_limits && s.q(i) >= arm_.joints[i].min_rad - 1e-9 && s.q(i) <= arm_.joints[i].max_rad + 1e-9;
    s.distance_rad = (s.q - current).norm();
  }
}

namespace {

void SortSolutions(std::vector<IkSolution>* s) {
  std::stable_sort(s->begin(), s->end(), [](const IkSolution& a, const IkSolution& b) {
    if (a.within_limits != b.within_limits) return a.within_limits;
    return a.distance_rad < b.distance_rad;
  });
}

std::string Mm(double v) {
  std::ostringstream os;
  os.precision(3);
  os << std::fixed << v;
  return os.str();
}

}  // namespace

void IkSolver::SolveClosedForm(const IkTarget& target, const Eigen::VectorXd& current, IkResult* result) const {
  result->solver = "closed_form";
  const double pos_tol = options_.position_tolerance_mm, ori_tol = options_.orientation_tolerance_rad;

  // All candidates for one orientation, checked; keeps the solutions (within tolerances) at the
  // front of sols[0..*kept) and returns the geometric failure.
  auto evaluate = [&](const IkTarget& t, Candidate* sols, int* kept, bool* any_in_limits) {
    int count = 0;
    const IkFailure geo = ClosedForm(t.p_in_base_mm, t.base_from_ee_rotation, current, sols, &count);
    CheckCandidates(t, current, sols, count);
    *any_in_limits = false;
    *kept = 0;
    for (int k = 0; k < count; ++k) {
      const Candidate& s = sols[k];
      if (!(s.position_error_mm <= pos_tol && s.orientation_error_rad <= ori_tol)) continue;  // not a solution
      *any_in_limits = *any_in_limits || s.within_limits;
      if (*kept != k) sols[*kept] = s;
      ++*kept;
    }
    return geo;
  };

  Candidate sols[kMaxCandidates];
  int kept = 0;
  bool in_limits = false;
  IkFailure failure = IkFailure::kNone;
  if (target.has_orientation) {
    failure = evaluate(target, sols, &kept, &in_limits);
    result->pitch_rad = PitchOfApproach(target.p_in_base_mm, target.base_from_ee_rotation.col(2));
  } else {
    // Position only: the reachable pitch closest to the preferred one.
    const double roll = options_.position_only_roll_rad;
    auto at_pitch = [&](double pitch, Candidate* out, int* out_kept, bool* ok) {
      return evaluate(IkTarget::PitchRoll(target.p_in_base_mm, pitch, roll), out, out_kept, ok);
    };
    bool any_geometric = false;
    const int steps = static_cast<int>(std::ceil(kPi / options_.pitch_step_rad));
    double found = std::numeric_limits<double>::quiet_NaN(), unreachable_side = 0.0;
    for (int k = 0; k <= steps && std::isnan(found); ++k) {
      for (int side : {1, -1}) {
        if (k == 0 && side < 0) continue;
        const double offset = side * std::min(k * options_.pitch_step_rad, kPi);
        bool ok = false;
        const IkFailure fl = at_pitch(options_.preferred_pitch_rad + offset, sols, &kept, &ok);
        any_geometric = any_geometric || fl == IkFailure::kNone;
        if (ok) {
          found = offset;
          unreachable_side = side * std::max(0, k - 1) * options_.pitch_step_rad;
          break;
        }
      }
    }
    if (std::isnan(found)) {
      failure = any_geometric ? IkFailure::kJointLimits : IkFailure::kOutOfReach;
      kept = 0;
    } else {
      if (found != 0.0) {
        // Bisect towards the preferred pitch: [unreachable_side, found] brackets the boundary.
        double bad = unreachable_side, good = found;
        Candidate tmp[kMaxCandidates];
        int tmp_kept = 0;
        for (int it = 0; it < 60 && std::abs(good - bad) > 1e-9; ++it) {
          const double mid = 0.5 * (bad + good);
          bool ok = false;
          at_pitch(options_.preferred_pitch_rad + mid, tmp, &tmp_kept, &ok);
          (ok ? good : bad) = mid;
        }
        found = good;
      }
      result->pitch_rad = Wrap(options_.preferred_pitch_rad + found);
      at_pitch(result->pitch_rad, sols, &kept, &in_limits);
    }
  }

  if (!in_limits && failure == IkFailure::kNone) failure = IkFailure::kJointLimits;
  // Sorted as SortSolutions sorts (stable: within limits first, then by distance), on indices;
  // insertion sort of at most four.
  auto before = [](const Candidate& a, const Candidate& b) {
    if (a.within_limits != b.within_limits) return a.within_limits;
    return a.distance_rad < b.distance_rad;
  };
  int order[kMaxCandidates];
  int n_out = 0;
  for (int k = 0; k < kept; ++k) {
    if (!options_.keep_out_of_limits && !sols[k].within_limits) continue;
    int pos = n_out++;
    for (; pos > 0 && before(sols[k], sols[order[pos - 1]]); --pos) order[pos] = order[pos - 1];
    order[pos] = k;
  }
  // Into the result, reusing its vectors' capacity.
  result->solutions.resize(n_out);
  for (int j = 0; j < n_out; ++j) {
    const Candidate& c = sols[order[j]];
    IkSolution& s = result->solutions[j];
    s.joints_rad = c.q;  // no allocation when it already holds 5 entries
    s.position_error_mm = c.position_error_mm;
    s.orientation_error_rad = c.orientation_error_rad;
    s.within_limits = c.within_limits;
    s.distance_rad = c.distance_rad;
    s.branch = c.branch;
  }
  result->reachable = in_limits;
  result->failure = in_limits ? IkFailure::kNone : failure;
  switch (result->failure) {
    case IkFailure::kOutOfReach:
      result->reason = "out of reach: the wrist point is outside the annulus the two pitch links can reach";
      break;
    case IkFailure::kJointLimits:
      result->reason = "joint limit: every geometric solution has a joint outside its limits";
      break;
    case IkFailure::kOrientationNotAchievable:
      result->reason =
          "orientation not achievable by a 5-DOF arm: the approach axis must lie in the vertical plane through "
          "the base axis and the target";
      break;
    default:
      result->reason.clear();
      break;
  }
}

IkResult IkSolver::SolveNumeric(const IkTarget& target, const Eigen::VectorXd& current) const {
  const NumericIkOptions& no = options_.numeric;
  const int n = arm_.dof();
  const bool ori = target.has_orientation;
  const int m = ori ? 6 : 3;
  const double wgt = no.orientation_weight_mm_per_rad;
  const Eigen::VectorXd lo = arm_.min_rad(), hi = arm_.max_rad();

  auto residual = [&](const Eigen::VectorXd& q, Eigen::VectorXd* e) {
    const Eigen::Isometry3d t = ForwardKinematicsIso(arm_, q);
    e->head<3>() = target.p_in_base_mm - t.translation();
    if (ori) e->tail<3>() = wgt * RotationVector(target.base_from_ee_rotation * t.linear().transpose());
  };
  // Converged well inside the tolerances, so FK(q) passes Finish's check with margin.
  auto converged = [&](const Eigen::VectorXd& e) {
    return e.head<3>().norm() < 1e-2 * options_.position_tolerance_mm &&
           (!ori || e.tail<3>().norm() / wgt < 1e-2 * options_.orientation_tolerance_rad);
  };
  // Levenberg-Marquardt on the weighted residual, projected onto the joint box after each step
  // (a hand-written loop: KDL's ChainIkSolverPos_LMA has no joint limits and no position-only mode).
  auto lm = [&](Eigen::VectorXd q, double* cost_out) {
    Eigen::VectorXd e(m), e_new(m);
    residual(q, &e);
    double cost = e.squaredNorm();
    double lambda = 1e-3;
    for (int it = 0; it < no.max_iterations && !converged(e); ++it) {
      Eigen::MatrixXd jac = GeometricJacobian(arm_, q).topRows(m);
      if (ori) jac.bottomRows<3>() *= wgt;
      const Eigen::MatrixXd h = jac.transpose() * jac;
      const Eigen::VectorXd g = jac.transpose() * e;
      bool improved = false;
      while (lambda < 1e10) {
        Eigen::MatrixXd a = h;
        a.diagonal() += lambda * (h.diagonal().array() + 1e-6).matrix();
        const Eigen::VectorXd q_new = (q + a.ldlt().solve(g)).cwiseMax(lo).cwiseMin(hi);
        residual(q_new, &e_new);
        const double c = e_new.squaredNorm();
        if (c < cost) {
          q = q_new;
          e = e_new;
          cost = c;
          lambda = std::max(lambda * 0.3, 1e-12);
          improved = true;
          break;
        }
        lambda *= 10.0;
      }
      if (!improved) break;  // a local minimum of the residual (within the limits)
    }
    *cost_out = cost;
    return q;
  };

  IkResult result;
  result.solver = "numeric";
  std::mt19937_64 rng(no.seed);
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_q;
  for (int start = 0; start <= no.restarts; ++start) {
    Eigen::VectorXd q0(n);
    if (start == 0) {
      q0 = current.cwiseMax(lo).cwiseMin(hi);
    } else {
      for (int i = 0; i < n; ++i) {
        // Random starts over one turn at most: wider limits only add 2 pi copies.
        std::uniform_real_distribution<double> u(std::max(lo(i), -kPi), std::min(hi(i), kPi));
        q0(i) = u(rng);
      }
    }
    double cost = 0;
    const Eigen::VectorXd q = lm(q0, &cost);
    if (cost < best_cost) {
      best_cost = cost;
      best_q = q;
    }
    IkSolution s;
    s.joints_rad = q;
    s.branch = "numeric";
    Finish(target, current, &s);
    if (s.position_error_mm > options_.position_tolerance_mm ||
        s.orientation_error_rad > options_.orientation_tolerance_rad || !s.within_limits)
      continue;
    bool duplicate = false;
    for (const IkSolution& o : result.solutions) {
      Eigen::VectorXd dq = o.joints_rad - s.joints_rad;
      for (int i = 0; i < n; ++i) dq(i) = Wrap(dq(i));
      duplicate = duplicate || dq.cwiseAbs().maxCoeff() < 1e-4;
    }
    if (!duplicate) result.solutions.push_back(s);
    if (static_cast<int>(result.solutions.size()) >= no.max_solutions) break;
  }
  SortSolutions(&result.solutions);
  result.reachable = !result.solutions.empty();
  double roll;
  if (ori) PitchRollFromRotation(target.p_in_base_mm, target.base_from_ee_rotation, &result.pitch_rad, &roll);
  if (result.reachable) return result;

  // Nearest pose: the least-squares minimum over all starts.
  result.has_nearest = true;
  result.nearest.joints_rad = best_q;
  result.nearest.branch = "numeric";
  Finish(target, current, &result.nearest);
  result.nearest_base_from_ee = ForwardKinematics(arm_, result.nearest.joints_rad);
  std::vector<Eigen::Isometry3d> frames;
  JointFrames(arm_, Eigen::VectorXd::Zero(n), &frames);
  const double dist = (target.p_in_base_mm - frames[0].translation()).norm();
  const std::string nearest = "; nearest pose " + Mm(result.nearest.position_error_mm) + " mm, " +
                              Mm(RadToDeg(result.nearest.orientation_error_rad)) + " deg away";
  int at_limit = -1;
  for (int i = 0; i < n && at_limit < 0; ++i)
    if (best_q(i) <= lo(i) + 1e-6 || best_q(i) >= hi(i) - 1e-6) at_limit = i;
  if (dist > reach_bound_mm_) {
    result.failure = IkFailure::kOutOfReach;
    result.reason = "out of reach: " + Mm(dist) + " mm from joint 1, the arm reaches at most " + Mm(reach_bound_mm_) +
                    " mm" + nearest;
  } else if (ori && n < 6 && result.nearest.position_error_mm <= options_.position_tolerance_mm) {
    result.failure = IkFailure::kOrientationNotAchievable;
    result.reason = "orientation not achievable by a " + std::to_string(n) + "-DOF arm at this position" + nearest;
  } else if (at_limit >= 0) {
    result.failure = IkFailure::kJointLimits;
    result.reason =
        "joint limit: the nearest pose holds joint " + std::to_string(at_limit + 1) + " at its limit" + nearest;
  } else {
    result.failure = IkFailure::kNoConvergence;
    result.reason = "no solution found from " + std::to_string(no.restarts + 1) + " starts" + nearest;
  }
  return result;
}

IkResult IkSolver::Solve(const IkTarget& target, const Eigen::VectorXd& current_rad) const {
  IkResult result;
  Solve(target, current_rad, &result);
  return result;
}

void IkSolver::Solve(const IkTarget& target, const Eigen::VectorXd& current_rad, IkResult* result) const {
  const auto t0 = std::chrono::steady_clock::now();
  GV_CHECK_ARG(result != nullptr, "IkSolver::Solve: result must not be null");
  GV_CHECK_ARG(target.p_in_base_mm.allFinite(), "IK target position must be finite");
  if (target.has_orientation) {
    GV_CHECK_ARG(target.base_from_ee_rotation.allFinite() && OrthonormalityError(target.base_from_ee_rotation) < 1e-6 &&
                     target.base_from_ee_rotation.determinant() > 0,
                 "IK target rotation must be a rotation matrix");
  }
  const Eigen::VectorXd& current = current_rad.size() == 0 ? zero_rad_ : current_rad;
  GV_CHECK_ARG(current.size() == arm_.dof(), "arm '", arm_.name, "' has ", arm_.dof(),
               " joints, the current configuration has ", current.size());
  GV_CHECK_ARG(current.allFinite(), "the current configuration must be finite");

  const bool closed =
      options_.solver == IkSolverKind::kClosedForm || (options_.solver == IkSolverKind::kAuto && family_.valid);
  if (closed) {
    // Every field SolveClosedForm does not write, reset (solutions keeps its capacity).
    result->has_nearest = false;
    result->nearest = IkSolution();
    result->nearest_base_from_ee = Rigid3d();
    result->pitch_rad = 0.0;
    SolveClosedForm(target, current, result);
    if (!result->reachable && options_.numeric_fallback) {
      IkResult num = SolveNumeric(target, current);
      if (num.reachable) {
        num.solver = "closed_form+numeric";
        *result = std::move(num);
      } else {
        result->has_nearest = true;
        result->nearest = num.nearest;
        result->nearest_base_from_ee = num.nearest_base_from_ee;
        result->reason +=
            num.reason.substr(num.reason.find(';') == std::string::npos ? num.reason.size() : num.reason.find(';'));
      }
    }
  } else {
    *result = SolveNumeric(target, current);
  }
  result->time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

IkResult SolveIk(const ArmModel& arm, const IkTarget& target, const Eigen::VectorXd& current_rad,
                 const IkOptions& options) {
  return IkSolver(arm, options).Solve(target, current_rad);
}

}  // namespace graspvision
