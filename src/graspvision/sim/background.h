// Procedural cluttered table standing behind the objects (paper A's images: tools on a workbench
// among other things). Physical sizes in mm so the clutter has a plausible scale at any distance.
#pragma once

#include <cstdint>

#include "graspvision/sim/scene.h"

namespace graspvision::sim {

// A table top of width_mm x height_mm at `mm_per_px`: wood or laminate grain, scratches, stains,
// papers with printed lines, cables, screws, nuts, coins, tape, pencils, boxes with their shadows.
// Deterministic in `seed`. Matte (no specular map).
PlanarObject MakeClutteredTable(double width_mm, double height_mm, double mm_per_px, uint64_t seed);

}  // namespace graspvision::sim
