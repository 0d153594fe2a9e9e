#include "graspvision/kinematics/arm_json.h"

namespace graspvision {

Json JsonJointsDeg(const Eigen::VectorXd& q_rad) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < q_rad.size(); ++i) out.push_back(JsonNumber(RadToDeg(q_rad(i))));
  return out;
}

Json JsonIkSolution(const IkSolution& s) {
  Json j;
  j["joints_deg"] = JsonJointsDeg(s.joints_rad);
  j["position_error_mm"] = JsonNumber(s.position_error_mm);
  j["orientation_error_deg"] = JsonNumber(RadToDeg(s.orientation_error_rad));
  j["within_limits"] = s.within_limits;
  j["distance_deg"] = JsonNumber(RadToDeg(s.distance_rad));
  j["branch"] = s.branch;
  return j;
}

Json JsonIkResult(const IkResult& r) {
  Json j;
  j["reachable"] = r.reachable;
  j["failure"] = IkFailureName(r.failure);
  j["reason"] = r.reason;
  j["solver"] = r.solver;
  j["pitch_deg"] = JsonNumber(RadToDeg(r.pitch_rad));
  j["solutions"] = Json::array();
  for (const IkSolution& s : r.solutions) j["solutions"].push_back(JsonIkSolution(s));
  if (r.has_nearest) {
    Json n = JsonIkSolution(r.nearest);
    n["base_from_ee"] = JsonTransform(r.nearest_base_from_ee);
    j["nearest"] = n;
  }
  j["time_us"] = JsonNumber(r.time_us);
  return j;
}

Json JsonArm(const ArmModel& arm) {
  Json j;
  j["name"] = arm.name;
  j["source"] = arm.source == ArmSource::kUrdf         ? "urdf"
                : arm.source == ArmSource::kDhStandard ? "dh_standard"
                                                       : "dh_modified";
  j["file"] = arm.source_path;
  j["dof"] = arm.dof();
  j["joints"] = Json::array();
  for (const RevoluteJoint& jt : arm.joints)
    j["joints"].push_back({{"name", jt.name}, {"min_deg", RadToDeg(jt.min_rad)}, {"max_deg", RadToDeg(jt.max_rad)}});
  return j;
}

}  // namespace graspvision
