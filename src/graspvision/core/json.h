// JSON shapes shared by every result graspvision prints (one shape per thing, STYLE.md §8).
//   matrix      -> array of rows: [[r00, r01, ...], ...]
//   vector      -> flat array
//   Rigid3d     -> {"R": 3x3, "t_mm": [x, y, z], "quaternion_xyzw": [...], "euler_zyx_deg": [...]}
// Non-finite numbers have no JSON spelling; they are written as null.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "graspvision/core/transform.h"

namespace graspvision {

using Json = nlohmann::ordered_json;

inline Json JsonNumber(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

template <typename Derived>
Json JsonVector(const Eigen::MatrixBase<Derived>& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(JsonNumber(v(i)));
  return out;
}

template <typename Derived>
Json JsonMatrix(const Eigen::MatrixBase<Derived>& m) {
  Json out = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(JsonNumber(m(r, c)));
    out.push_back(row);
  }
  return out;
}

inline Json JsonVector(const std::vector<double>& v) {
  Json out = Json::array();
  for (double x : v) out.push_back(JsonNumber(x));
  return out;
}

inline Json JsonTransform(const Rigid3d& b_from_a) {
  Json out;
  out["R"] = JsonMatrix(b_from_a.rotation_matrix());
  out["t_mm"] = JsonVector(b_from_a.translation_mm());
  out["quaternion_xyzw"] = JsonVector(b_from_a.quaternion_xyzw());
  const Eigen::Vector3d e = b_from_a.euler_zyx();
  out["euler_zyx_deg"] = Json::array({RadToDeg(e(0)), RadToDeg(e(1)), RadToDeg(e(2))});
  return out;
}

}  // namespace graspvision
