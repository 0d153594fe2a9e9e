// graspvision bench tag | bench ik: paper B's tag-pose accuracy experiment and the IK solver
// comparison, with a report (JSON, CSV, gnuplot plots, one self-contained HTML page) in --out.
#include <iostream>

#include "graspvision/cli/bench_report.h"
#include "graspvision/cli/command.h"
#include "graspvision/cli/progress.h"
#include "graspvision/experiments/ik_bench.h"
#include "graspvision/experiments/tag_bench.h"

namespace graspvision::cli {
namespace {

using experiments::BenchOptions;
using experiments::Report;

int RunBenchIk(int argc, char** argv) {
  CLI::App app(
      "IK solvers on the same random reachable targets: closed form (paper's 5-DOF arm) vs KDL LMA vs "
      "graspvision's numeric IK; UR5 with the numeric solvers");
  BenchOptions options;
  options.out_dir = "bench-out/ik";
  experiments::IkBenchOptions ik;
  bool json = false;
  AddBenchOptions(app, &options, &json);
  app.add_option("--targets", ik.targets, "targets per arm (0 = 10000, or 1000 with --quick)")->capture_default_str();
  double perturb_deg = RadToDeg(ik.perturb_rad);
  app.add_option("--perturb-deg", perturb_deg, "warm-start perturbation per joint, uniform +- (deg)")
      ->capture_default_str();
  if (!Parse(app, argc, argv)) return kExitOk;
  ik.perturb_rad = DegToRad(perturb_deg);
  ProgressBar bar("bench ik");
  options.progress = [&](int done, int total, const std::string& label) { bar.Update(done, total, label); };
  const Report report = experiments::RunIkBench(options, ik);
  bar.Finish();
  return FinishBench(report, options, json);
}

int RunBenchTag(int argc, char** argv) {
  CLI::App app(
      "Paper B's tag-pose accuracy on rendered 640x480 frames (25 mm tag36h11 at 200/300/400 mm, tilts "
      "0-60 deg, blur, noise, six illuminations, lens distortion): graspvision's variants vs the plain "
      "IPPE floor, libapriltag's estimate_tag_pose and OpenCV aruco, same frames");
  BenchOptions options;
  options.out_dir = "bench-out/tag";
  experiments::TagBenchOptions tag;
  bool json = false;
  AddBenchOptions(app, &options, &json);
  app.add_option("--repeats", tag.repeats,
                 "frames per (distance, tilt, illumination) cell (0 = 3, or 1 on every other tilt with --quick)")
      ->capture_default_str();
  bool srgb = false;
  app.add_flag("--srgb", srgb, "give every method the frame as rendered (gamma 2.2), not linearised");
  if (!Parse(app, argc, argv)) return kExitOk;
  tag.linearize = !srgb;
  ProgressBar bar("bench tag");
  options.progress = [&](int done, int total, const std::string& label) { bar.Update(done, total, label); };
  const Report report = experiments::RunTagBench(options, tag);
  bar.Finish();
  return FinishBench(report, options, json);
}

}  // namespace

GV_REGISTER_COMMAND("bench tag", 82, "paper B's tag-pose accuracy vs libapriltag and aruco, with a plotted report",
                    RunBenchTag);
GV_REGISTER_COMMAND("bench ik", 83, "closed-form IK vs KDL LMA vs numeric IK on the same targets, with a report",
                    RunBenchIk);

}  // namespace graspvision::cli
