#include "graspvision/calib/handeye.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

namespace graspvision::calib {
namespace {

struct Method {
  const char* name;
  cv::HandEyeCalibrationMethod id;
};
const Method kMethods[] = {{"Tsai", cv::CALIB_HAND_EYE_TSAI},
                           {"Park", cv::CALIB_HAND_EYE_PARK},
                           {"Horaud", cv::CALIB_HAND_EYE_HORAUD},
                           {"Andreff", cv::CALIB_HAND_EYE_ANDREFF},
                           {"Daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};

Eigen::Vector3d LogRotation(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

Rigid3d Perturb(const Rigid3d& base, const Eigen::Vector3d& omega, const Eigen::Vector3d& dt) {
  const double angle = omega.norm();
  const Eigen::Matrix3d dr =
      angle > 0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  return Rigid3d(Eigen::Matrix3d(dr * base.rotation_matrix()), base.translation_mm() + dt);
}

// Rotation closest (Frobenius) to the mean of rotation matrices: the chordal L2 mean.
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Z that best explains X: mean over stations of G[i] * X * B[i].
Rigid3d MeanZ(const std::vector<Rigid3d>& g, const std::vector<Rigid3d>& b, const Rigid3d& x) {
  Eigen::Matrix3d r_sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < g.size(); ++i) {
    const Rigid3d z = g[i] * x * b[i];
    r_sum += z.rotation_matrix();
    t_sum += z.translation_mm();
  }
  return Rigid3d(ProjectToRotation(r_sum), t_sum / g.size());
}

// Per-station residual of the measured cam_from_target against X^-1 G^-1 Z (see the header).
void StationResidual(const Rigid3d& g, const Rigid3d& b, const Rigid3d& x, const Rigid3d& z, double weight,
                     Eigen::Ref<Eigen::VectorXd> r) {
  const Rigid3d pred = x.inverse() * g.inverse() * z;
  r.head<3>() = weight * LogRotation(b.rotation_matrix().transpose() * pred.rotation_matrix());
  r.tail<3>() = pred.translation_mm() - b.translation_mm();
}

double Cost(const std::vector<Rigid3d>& g, const std::vector<Rigid3d>& b, const Rigid3d& x, const Rigid3d& z,
            double weight) {
  Eigen::VectorXd r(6);
  double sum = 0;
  for (size_t i = 0; i < g.size(); ++i) {
    StationResidual(g[i], b[i], x, z, weight, r);
    sum += r.squaredNorm();
  }
  return std::sqrt(sum / g.size());
}

struct JointFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;

  const std::vector<Rigid3d>* g;
  const std::vector<Rigid3d>* b;
  Rigid3d x0, z0;
  double weight;

  int inputs() const { return 12; }
  int values() const { return static_cast<int>(6 * g->size()); }
  void Decode(const Eigen::VectorXd& p, Rigid3d* x, Rigid3d* z) const {
    *x = Perturb(x0, p.segment<3>(0), p.segment<3>(3));
    *z = Perturb(z0, p.segment<3>(6), p.segment<3>(9));
  }
  int operator()(const Eigen::VectorXd& p, Eigen::VectorXd& fvec) const {
    Rigid3d x, z;
    Decode(p, &x, &z);
    for (size_t i = 0; i < g->size(); ++i) StationResidual((*g)[i], (*b)[i], x, z, weight, fvec.segment<6>(6 * i));
    return 0;
  }
};

void FillFit(const std::vector<Rigid3d>& g, const std::vector<Rigid3d>& b, const HandEyeOptions& o, HandEyeResult* r) {
  r->residuals.clear();
  double sr = 0, st = 0;
  Eigen::VectorXd res(6);
  for (size_t i = 0; i < g.size(); ++i) {
    StationResidual(g[i], b[i], r->x, r->z, 1.0, res);
    HandEyeResidual h{RadToDeg(res.head<3>().norm()), res.tail<3>().norm()};
    sr += h.rotation_deg * h.rotation_deg;
    st += h.translation_mm * h.translation_mm;
    r->residuals.push_back(h);
  }
  r->rms_rotation_deg = std::sqrt(sr / g.size());
  r->rms_translation_mm = std::sqrt(st / g.size());
  r->cost = Cost(g, b, r->x, r->z, o.rotation_weight_mm_per_rad);
}

void CheckDegeneracy(const std::vector<Rigid3d>& g, const HandEyeOptions& o) {
  std::vector<Eigen::Vector3d> axes;
  for (size_t i = 0; i < g.size(); ++i)
    for (size_t j = i + 1; j < g.size(); ++j) {
      const Eigen::AngleAxisd aa((g[i].inverse() * g[j]).rotation_matrix());
      if (RadToDeg(aa.angle()) >= o.min_relative_rotation_deg) axes.push_back(aa.axis());
    }
  GV_CHECK_DATA(!axes.empty(), "hand-eye: the robot poses hardly rotate (every relative rotation < ",
                o.min_relative_rotation_deg, " deg); rotate the gripper between poses, about two or more axes");
  double spread = 0;
  for (size_t i = 0; i < axes.size(); ++i)
    for (size_t j = i + 1; j < axes.size(); ++j)
      spread = std::max(spread, RadToDeg(std::acos(std::min(1.0, std::abs(axes[i].dot(axes[j]))))));
  GV_CHECK_DATA(spread >= o.min_axis_spread_deg, "hand-eye: degenerate robot motion, all relative rotations are about ",
                "parallel axes (largest angle between axes ", spread, " deg < ", o.min_axis_spread_deg,
                "); the translation along that axis is unobservable: add poses rotating about a second axis");
}

// Steps 1-3 for a given G (no convention check).
HandEyeResult Solve(const std::vector<Rigid3d>& g, const std::vector<Rigid3d>& b, const HandEyeOptions& o) {
  HandEyeResult out;
  out.setup = o.setup;
  std::vector<cv::Mat> rg, tg, rb, tb;
  for (size_t i = 0; i < g.size(); ++i) {
    cv::Mat m;
    cv::eigen2cv(Eigen::Matrix3d(g[i].rotation_matrix()), m);
    rg.push_back(m);
    cv::eigen2cv(Eigen::Vector3d(g[i].translation_mm()), m);
    tg.push_back(m.clone());
    cv::eigen2cv(Eigen::Matrix3d(b[i].rotation_matrix()), m);
    rb.push_back(m.clone());
    cv::eigen2cv(Eigen::Vector3d(b[i].translation_mm()), m);
    tb.push_back(m.clone());
  }
  double best_cost = std::numeric_limits<double>::infinity();
  for (const Method& m : kMethods) {
    HandEyeMethodResult mr;
    mr.method = m.name;
    try {
      cv::Mat r_cv, t_cv;
      cv::calibrateHandEye(rg, tg, rb, tb, r_cv, t_cv, m.id);
      Eigen::Matrix3d r;
      Eigen::Vector3d t;
      cv::cv2eigen(r_cv, r);
      cv::cv2eigen(t_cv, t);
      // On data that does not fit (the convention check's inverted poses) a linear method can
      // return a reflection; that is no candidate.
      if (r.allFinite() && t.allFinite() && OrthonormalityError(r) < 1e-6 && r.determinant() > 0) {
        mr.x = Rigid3d(r, t);
        HandEyeResult fit;
        fit.x = mr.x;
        fit.z = MeanZ(g, b, mr.x);
        FillFit(g, b, o, &fit);
        mr.rms_rotation_deg = fit.rms_rotation_deg;
        mr.rms_translation_mm = fit.rms_translation_mm;
        mr.cost = fit.cost;
        mr.valid = std::isfinite(fit.cost);
      }
    } catch (const cv::Exception&) {
      mr.valid = false;
    }
    if (mr.valid && mr.cost < best_cost) {
      best_cost = mr.cost;
      out.best_initial_method = mr.method;
      out.x = mr.x;
      out.z = MeanZ(g, b, mr.x);
    }
    out.methods.push_back(mr);
  }
  if (out.best_initial_method.empty()) throw InternalError("hand-eye: every OpenCV method failed");
  if (o.refine) {
    // Start from every valid method and keep the lowest final cost: LM never raises its start's
    // cost, so the result is never worse (in cost) than any single method.
    for (const auto& mr : out.methods) {
      if (!mr.valid) continue;
      JointFunctor f{&g, &b, mr.x, MeanZ(g, b, mr.x), o.rotation_weight_mm_per_rad};
      Eigen::NumericalDiff<JointFunctor, Eigen::Central> nd(f);
      Eigen::LevenbergMarquardt<Eigen::NumericalDiff<JointFunctor, Eigen::Central>> lm(nd);
      lm.parameters.maxfev = o.max_iterations * 25;
      lm.parameters.xtol = 1e-14;
      lm.parameters.ftol = 1e-14;
      Eigen::VectorXd p = Eigen::VectorXd::Zero(12);
      lm.minimize(p);
      Rigid3d x, z;
      f.Decode(p, &x, &z);
      const double c = Cost(g, b, x, z, o.rotation_weight_mm_per_rad);
      if (c < best_cost) {
        best_cost = c;
        out.x = x;
        out.z = z;
        out.refined = true;
        out.iterations = static_cast<int>(lm.iter);
      }
    }
  }
  FillFit(g, b, o, &out);
  return out;
}

std::vector<Rigid3d> Inverted(const std::vector<Rigid3d>& poses) {
  std::vector<Rigid3d> out;
  for (const auto& p : poses) out.push_back(p.inverse());
  return out;
}

}  // namespace

std::string HandEyeSetupName(HandEyeSetup setup) {
  return setup == HandEyeSetup::kEyeInHand ? "eye-in-hand" : "eye-to-hand";
}

HandEyeSetup ParseHandEyeSetup(const std::string& s) {
  if (s == "eye-in-hand") return HandEyeSetup::kEyeInHand;
  if (s == "eye-to-hand") return HandEyeSetup::kEyeToHand;
  throw InvalidArgument("hand-eye setup must be eye-in-hand or eye-to-hand, got '" + s + "'");
}

void HandEyeOptions::Check() const {
  GV_CHECK_ARG(rotation_weight_mm_per_rad > 0, "HandEyeOptions.rotation_weight_mm_per_rad must be > 0");
  GV_CHECK_ARG(max_iterations >= 1, "HandEyeOptions.max_iterations must be >= 1");
  GV_CHECK_ARG(convention_ratio > 1, "HandEyeOptions.convention_ratio must be > 1");
  GV_CHECK_ARG(min_axis_spread_deg >= 0 && min_relative_rotation_deg >= 0,
               "HandEyeOptions degeneracy thresholds must be >= 0");
}

HandEyeResult CalibrateHandEye(const std::vector<Rigid3d>& base_from_gripper,
                               const std::vector<Rigid3d>& cam_from_target, const HandEyeOptions& options) {
  options.Check();
  GV_CHECK_DATA(base_from_gripper.size() == cam_from_target.size(), "hand-eye: ", base_from_gripper.size(),
                " robot poses but ", cam_from_target.size(), " target poses; they must pair up one to one");
  GV_CHECK_DATA(base_from_gripper.size() >= 3, "hand-eye: ", base_from_gripper.size(),
                " poses given, at least 3 are needed (10-20 recommended)");
  const bool in_hand = options.setup == HandEyeSetup::kEyeInHand;
  const std::vector<Rigid3d> g = in_hand ? base_from_gripper : Inverted(base_from_gripper);
  CheckDegeneracy(g, options);
  HandEyeResult out = Solve(g, cam_from_target, options);
  if (options.check_convention) {
    try {
      const HandEyeResult inv = Solve(Inverted(g), cam_from_target, options);
      out.inverted_cost = inv.cost;
      if (inv.cost * options.convention_ratio < out.cost &&
          out.rms_rotation_deg > options.convention_min_rotation_deg) {
        out.convention_suspect = true;
        std::ostringstream w;
        w << std::setprecision(3) << "the robot poses fit " << out.cost / std::max(inv.cost, 1e-12)
          << "x better inverted (RMS residual " << inv.rms_rotation_deg << " deg / " << inv.rms_translation_mm
          << " mm instead of " << out.rms_rotation_deg << " deg / " << out.rms_translation_mm
          << " mm): they look like gripper_from_base; invert each pose to give base_from_gripper, or, if they "
             "are base_from_gripper, use --setup "
          << HandEyeSetupName(in_hand ? HandEyeSetup::kEyeToHand : HandEyeSetup::kEyeInHand);
        out.warnings.push_back(w.str());
      }
    } catch (const Error&) {
      // The inverted poses being degenerate says nothing against the given ones.
    }
  }
  return out;
}

std::vector<Rigid3d> LoadPoseCsv(const std::string& path, double unit_tolerance) {
  const std::string text = ReadFile(path);
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool header = false;
  std::vector<Rigid3d> poses;
  auto trim = [](std::string s) {
    s.erase(std::remove_if(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); }), s.end());
    return s;
  };
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (!header) {
      GV_CHECK_DATA(t == "x_mm,y_mm,z_mm,qx,qy,qz,qw", path, " line ", line_no,
                    ": header must be x_mm,y_mm,z_mm,qx,qy,qz,qw, got '", line, "'");
      header = true;
      continue;
    }
    std::vector<double> v;
    std::stringstream cells(t);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      size_t used = 0;
      double d = 0;
      try {
        d = std::stod(cell, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      GV_CHECK_DATA(used == cell.size() && !cell.empty() && std::isfinite(d), path, " line ", line_no, ": '", cell,
                    "' is not a number");
      v.push_back(d);
    }
    GV_CHECK_DATA(v.size() == 7, path, " line ", line_no, ": expected 7 values (x_mm,y_mm,z_mm,qx,qy,qz,qw), got ",
                  v.size());
    const double norm = Eigen::Vector4d(v[3], v[4], v[5], v[6]).norm();
    GV_CHECK_DATA(std::abs(norm - 1.0) <= unit_tolerance, path, " line ", line_no, ": quaternion norm ", norm,
                  " is not 1 (a non-orthonormal rotation; |q| must be 1 within ", unit_tolerance, ")");
    poses.push_back(
        Rigid3d::FromQuaternionXYZW(Eigen::Vector4d(v[3], v[4], v[5], v[6]), Eigen::Vector3d(v[0], v[1], v[2])));
  }
  GV_CHECK_DATA(header, path, ": empty, expected the header x_mm,y_mm,z_mm,qx,qy,qz,qw");
  return poses;
}

void SavePoseCsv(const std::string& path, const std::vector<Rigid3d>& poses) {
  std::ostringstream os;
  os << std::setprecision(17) << "x_mm,y_mm,z_mm,qx,qy,qz,qw\n";
  for (const auto& p : poses) {
    const Eigen::Vector3d t = p.translation_mm();
    const Eigen::Vector4d q = p.quaternion_xyzw();
    os << t.x() << "," << t.y() << "," << t.z() << "," << q(0) << "," << q(1) << "," << q(2) << "," << q(3) << "\n";
  }
  WriteFileAtomic(path, os.str());
}

ChessboardPose DetectChessboardPose(const cv::Mat& image, const CameraModel& camera, cv::Size board_inner_corners,
                                    double square_mm) {
  camera.Check();
  GV_CHECK_ARG(board_inner_corners.width >= 2 && board_inner_corners.height >= 2,
               "chessboard needs >= 2x2 inner corners");
  GV_CHECK_ARG(square_mm > 0, "chessboard square must be > 0 mm, got ", square_mm);
  GV_CHECK_ARG(!image.empty() && image.depth() == CV_8U, "DetectChessboardPose needs an 8-bit image");
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image;
  ChessboardPose out;
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(gray, board_inner_corners, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return out;
  cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
  std::vector<cv::Point3f> obj;
  for (int r = 0; r < board_inner_corners.height; ++r)
    for (int c = 0; c < board_inner_corners.width; ++c)
      obj.emplace_back(static_cast<float>(c * square_mm), static_cast<float>(r * square_mm), 0.f);
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(obj, corners, camera.camera_matrix_cv(), camera.distortion_cv(), rvec, tvec)) return out;
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, camera.camera_matrix_cv(), camera.distortion_cv(), proj);
  double sum = 0;
  for (size_t i = 0; i < proj.size(); ++i) {
    const cv::Point2f d = proj[i] - corners[i];
    sum += d.dot(d);
  }
  cv::Mat r_cv;
  cv::Rodrigues(rvec, r_cv);
  Eigen::Matrix3d r;
  cv::cv2eigen(r_cv, r);
  out.cam_from_target = Rigid3d(r, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  out.reprojection_rmse_px = std::sqrt(sum / proj.size());
  out.found = true;
  return out;
}

}  // namespace graspvision::calib
