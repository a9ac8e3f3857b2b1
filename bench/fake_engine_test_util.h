// An engine for the harness's unit tests: renders nothing, reports what the test sets, and
// remembers what it was asked to render.
#pragma once

#include <functional>
#include <vector>

#include "rtb/error.h"
#include "rtb/render.h"

namespace rtb::bench {

struct FakeEngine : Engine {
  double seconds = 0.01;                           // renderSeconds of every render
  std::function<RayCounts(int render)> rays = [](int) { return RayCounts{100, 10, 5, 20}; };
  int failAt = -1;                                 // the render (0-based) that throws rtb::Error
  std::vector<RenderSettings> renders;             // every render's settings, in order

  std::string name() const override { return "fake"; }
  void build(const FlatScene&) override {}
  RenderResult render(const RenderSettings& s, const ProgressFn&) override {
    const int n = int(renders.size());
    renders.push_back(s);
    if (n == failAt) throw Error("fake device lost");
    RenderResult r;
    r.engine = "fake", r.device = "fake device", r.threads = 3;
    r.renderSeconds = seconds, r.wallSeconds = 2 * seconds, r.buildSeconds = 0.5;
    r.rays = rays(n);
    r.image = Image(s.width, s.height);
    return r;
  }
  std::vector<RayRecord> tracePixel(const RenderSettings&, std::uint32_t, std::uint32_t,
                                    std::optional<std::uint32_t>) override {
    return {};
  }
};

}  // namespace rtb::bench
