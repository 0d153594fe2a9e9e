#include "graspvision/geometry/affine.h"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "graspvision/core/error.h"

namespace graspvision::geometry {

const char* ToString(Model2d model) { return model == Model2d::kAffine ? "affine" : "homography"; }

Model2d Model2dFromString(const std::string& name) {
  if (name == "affine") return Model2d::kAffine;
  if (name == "homography") return Model2d::kHomography;
  throw InvalidArgument(detail::Concat("model must be affine or homography, got '", name, "'"));
}

int MinimalSampleSize(Model2d model) { return model == Model2d::kAffine ? 3 : 4; }

Eigen::Vector2d Apply(const Eigen::Matrix3d& dst_from_src, const Eigen::Vector2d& p_src) {
  const Eigen::Vector3d q = dst_from_src * p_src.homogeneous();
  return q.hnormalized();
}

bool FitAffine(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
               Eigen::Matrix3d* dst_from_src, double min_condition) {
  GV_CHECK_ARG(src.size() == dst.size(), "FitAffine: ", src.size(), " source vs ", dst.size(), " target points");
  const size_t n = src.size();
  if (n < 3) return false;
  // Centring decouples the translation: A = Cov(dst, src) Cov(src)^-1, t = mean_dst - A mean_src.
  Eigen::Vector2d ms = Eigen::Vector2d::Zero(), md = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    ms += src[i];
    md += dst[i];
  }
  ms /= double(n);
  md /= double(n);
  Eigen::Matrix2d ss = Eigen::Matrix2d::Zero(), ds = Eigen::Matrix2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = src[i] - ms, b = dst[i] - md;
    ss += a * a.transpose();
    ds += b * a.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(ss);
  const Eigen::Vector2d ev = eig.eigenvalues();  // ascending
  if (!(ev(1) > 0) || std::sqrt(std::max(ev(0), 0.0) / ev(1)) < min_condition) return false;
  const Eigen::Matrix2d a = ds * ss.inverse();
  if (!a.allFinite()) return false;
  dst_from_src->setIdentity();
  dst_from_src->topLeftCorner<2, 2>() = a;
  dst_from_src->topRightCorner<2, 1>() = md - a * ms;
  return true;
}

namespace {
// Hartley normalisation: centroid to the origin, mean distance sqrt(2).
bool Normalizer(const std::vector<Eigen::Vector2d>& p, Eigen::Matrix3d* t) {
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& x : p) m += x;
  m /= double(p.size());
  double d = 0;
  for (const auto& x : p) d += (x - m).norm();
  d /= double(p.size());
  if (!(d > 1e-12)) return false;
  const double s = std::sqrt(2.0) / d;
  *t << s, 0, -s * m.x(), 0, s, -s * m.y(), 0, 0, 1;
  return true;
}
}  // namespace

bool FitHomography(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
                   Eigen::Matrix3d* dst_from_src) {
  GV_CHECK_ARG(src.size() == dst.size(), "FitHomography: ", src.size(), " source vs ", dst.size(), " target points");
  const size_t n = src.size();
  if (n < 4) return false;
  Eigen::Matrix3d ts, td;
  if (!Normalizer(src, &ts) || !Normalizer(dst, &td)) return false;
  // Two DLT rows per pair; accumulate A^T A (9x9) so memory stays constant for many pairs.
  Eigen::Matrix<double, 9, 9> ata = Eigen::Matrix<double, 9, 9>::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = ts * src[i].homogeneous();
    const Eigen::Vector3d y = td * dst[i].homogeneous();
    Eigen::Matrix<double, 2, 9> a;
    a << 0, 0, 0, -y.z() * x.transpose(), y.y() * x.transpose(),  //
        y.z() * x.transpose(), 0, 0, 0, -y.x() * x.transpose();
    ata += a.transpose() * a;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(ata);
  const Eigen::Matrix<double, 9, 1> h = eig.eigenvectors().col(0);
  // A rank-deficient system (<8 independent equations) has a second near-zero eigenvalue.
  if (!(eig.eigenvalues()(1) > 1e-12 * std::max(1.0, eig.eigenvalues()(8)))) return false;
  Eigen::Matrix3d hn;
  hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d hm = td.inverse() * hn * ts;
  if (std::abs(hm(2, 2)) < 1e-12 || !hm.allFinite()) return false;
  hm /= hm(2, 2);
  *dst_from_src = hm;
  return true;
}

bool FitModel2d(Model2d model, const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst,
                Eigen::Matrix3d* dst_from_src) {
  return model == Model2d::kAffine ? FitAffine(src, dst, dst_from_src) : FitHomography(src, dst, dst_from_src);
}

double RmseTransfer(const Eigen::Matrix3d& dst_from_src, const std::vector<Eigen::Vector2d>& src,
                    const std::vector<Eigen::Vector2d>& dst) {
  GV_CHECK_ARG(src.size() == dst.size(), "RmseTransfer: ", src.size(), " source vs ", dst.size(), " target points");
  if (src.empty()) return 0.0;
  double s = 0;
  for (size_t i = 0; i < src.size(); ++i) s += (Apply(dst_from_src, src[i]) - dst[i]).squaredNorm();
  return std::sqrt(s / double(src.size()));
}

double RmsTransformDifference(const Eigen::Matrix3d& a_from_src, const Eigen::Matrix3d& b_from_src, double width_px,
                              double height_px, int grid) {
  GV_CHECK_ARG(grid >= 2 && width_px > 0 && height_px > 0, "RmsTransformDifference: bad grid or size");
  double s = 0;
  for (int i = 0; i < grid; ++i)
    for (int j = 0; j < grid; ++j) {
      const Eigen::Vector2d p((width_px - 1) * i / (grid - 1), (height_px - 1) * j / (grid - 1));
      s += (Apply(a_from_src, p) - Apply(b_from_src, p)).squaredNorm();
    }
  return std::sqrt(s / (grid * grid));
}

}  // namespace graspvision::geometry
