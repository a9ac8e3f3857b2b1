// The naive engine (Scratchapixel style): one thread, every ray against every triangle
// (Moeller-Trumbore), true recursion through the shared integrator. The O(triangles) baseline.
#pragma once

#include <memory>

#include "rtb/render.h"

namespace rtb {

// options.doublePrecision selects the double-precision build (the numerical reference);
// options.minWeight is forwarded to the integrator. Other options are ignored.
std::unique_ptr<Engine> makeNaiveEngine(const EngineOptions& options);

}  // namespace rtb
