// The naive engine's result as the reference other engines are compared against in tests: the
// same integrator and intersector, pixel for pixel, with rows spread over the cores (the naive
// engine itself is one thread, and it is the slow half of every comparison). The result is the
// naive engine's bit for bit (tested), so it is cached on disk when RTB_TEST_CACHE names a folder:
// every test binary of a CI run then pays for each reference once. The cache key covers the scene,
// the settings and a hash of the reference code (shading, integrator, naive intersector, built-in
// scenes), so an edit to any of them invalidates it.
#pragma once

#include <string>

#include "rtb/render.h"

namespace rtb {

// sceneSpec names the scene for the cache (a built-in spec); empty: no caching.
RenderResult naiveReference(const FlatScene& scene, const RenderSettings& settings, float minWeight = 0.0f,
                            const std::string& sceneSpec = "");

}  // namespace rtb
