// Embedded default objects: the paper's two hand tools and AprilTag targets, generated
// procedurally and deterministically (the same bytes on every run), so graspvision is testable and
// demonstrable with nothing from outside (METHOD.md A.1, B.4; issue #3).
//
// Tools (texture 4 px/mm, frontal view, mask = the tool's outline, holes included):
//   wrench: a 22 mm combination wrench, 270 x 52 mm texture (open end left, ring end right),
//           chrome-vanadium shading with brushed grain, a satin I-beam panel with engraved
//           markings, bevelled edges, scratches and grime of use.
//   pliers: 200 mm combination pliers, 205 x 72 mm texture (jaws left, handles right), forged
//           head with serrated jaws, a rivet, black/yellow dipped grips, scratches and grime on
//           the steel.
// Markers (METHOD.md A.1): two matte coloured circles of radius 7.5 mm stuck on each tool; their
// centres are keypoints_px[0] = k1 (red, BGR (30, 38, 215), HSV hue ~2 on OpenCV's 0..180 scale) and keypoints_px[1] =
// k2 (blue, BGR (205, 95, 25), HSV hue ~105 on OpenCV's 0..180 scale). Tool frame of the paper: origin K2, X axis K2 ->
// K1. Nothing else on the tools is saturated red or blue.
#pragma once

#include <memory>
#include <string>

#include "graspvision/sim/scene.h"

namespace graspvision::sim {

constexpr double kMarkerRadiusMm = 7.5;
constexpr double kToolPxPerMm = 4.0;

std::shared_ptr<PlanarObject> MakeWrench();
std::shared_ptr<PlanarObject> MakePliers();

// An AprilTag on a white card: the family's bitmap (libapriltag apriltag_to_image) plus one extra
// white cell all round. `tag_size_mm` follows AprilTag 3's pose convention (TagInfo): for
// tag36h11 the outer edge of the black border. keypoints_px = the four corners in detection order
// (TagInfo::corners_px). Families: tag36h11, tag36h10, tag25h9, tag16h5, tagCircle21h7,
// tagCircle49h12, tagStandard41h12, tagStandard52h13, tagCustom48h12. Throws InvalidArgument for
// an unknown family, an id outside the family or a non-positive size.
std::shared_ptr<PlanarObject> MakeTagTarget(const std::string& family = "tag36h11", int id = 0,
                                            double tag_size_mm = 25.0);

// By embedded name: "wrench", "pliers", "tag:<family>:<id>" (size `tag_size_mm`). Throws
// InvalidArgument naming the accepted forms otherwise.
std::shared_ptr<PlanarObject> MakeEmbeddedObject(const std::string& name, double tag_size_mm = 25.0);

// Turns a region of a texture into shaded metal: rounded/bevelled relief from the distance to
// the region's edge (`round_mm`: radius of the rounding, `relief_mm`: its height), brushed grain
// along `grain_angle_deg`, baked environment shading for the reference look, and the specular and
// surface_slope maps used by the illumination model. `region` is 8-bit (255 = this metal part).
void ShadeMetal(PlanarObject* obj, const cv::Mat& region, const cv::Scalar& base_bgr, double round_mm, double relief_mm,
                double grain_angle_deg, double polish, uint64_t seed);

}  // namespace graspvision::sim
