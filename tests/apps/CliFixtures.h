#pragma once
// Scenes and maps the command-line tests share, each baked once per test process (a small
// static cache) so that splitting a file's checks into one case per behaviour does not bake
// the same map again for every case.

#include <string>

namespace dsm::test {

/// A semi-transparent quad (opacity 0.5) at depth 5 over a homogeneous slab of extinction 0.5
/// between depths 7 and 9 and an opaque ground at depth 10.5, under a directional light 10
/// units up over a 4 x 4 window, a 16 x 16 map of 2 x 2 samples, box filter, lossless.
extern const char* const SLAB_SCENE;

/// V behind the quad and the slab: 0.5 exp(-0.5 * 2).
extern const double BEHIND_BOTH;

/// The slab scene written as tmp/slab.json; returns its path.
std::string slabScene();

/// The slab scene's map, tmp/slab.dtex, baked once (--quiet); returns its path.
std::string bakedSlabMap();

/// A 16 x 16 float16 map whose left half is a card of opacity 1e-4 (V rounds to 1 in float16)
/// and right half a card of opacity 0.5: pixels with nodes but V = 1 at every depth.
std::string bakedFaintMap();

/// The slab scene with its light a million units up (far 2e6): a map with a depth origin.
std::string bakedFarSlabMap();

/// A hand-made 3 x 1 map: V 0.6 from depth 3 (light lost before the first node), a step from
/// 1 to 0.5 at depth 2, and V = 1 at depths 4 and 6 (fully lit).
std::string firstNodeMap();

/// The folder `dsm example` wrote once (scene.json, smoke.vdb); returns its path.
std::string exampleFolder();

} // namespace dsm::test
