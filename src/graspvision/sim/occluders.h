// Occluder objects of the paper's complex set (METHOD.md A.7: scissors, awl, coil over the tool).
#pragma once

#include <cstdint>

#include "graspvision/sim/scene.h"

namespace graspvision::sim {

// A procedurally generated occluder whose longest side is about `length_mm`; deterministic in
// `seed`. kObject returns the pliers when `target_name` is "wrench", else the wrench (scaled).
// The object frame is that of scene.h; the occluder's "anchor" (the point placed over the
// target) is the texture centre.
PlanarObject MakeOccluderObject(OccluderKind kind, double length_mm, uint64_t seed, const std::string& target_name);

}  // namespace graspvision::sim
