#include "naive/naive_engine.h"

#include <chrono>
#include <optional>
#include <vector>

#include "naive/naive_intersector.h"
#include "rtb/error.h"
#include "tile_scheduler.h"
#include "trace_pixel.h"

namespace rtb {
namespace {

template <class Real, bool Watertight>
class NaiveEngine final : public Engine {
 public:
  explicit NaiveEngine(const EngineOptions& options) : m_options(options) {}
  std::string name() const override {
    return std::string(sizeof(Real) == 8 ? "naive-double" : "naive") + (Watertight ? "-watertight" : "");
  }

  std::uint64_t estimateHostBytes(std::uint64_t triangles, const RenderSettings& s) const override {
    // Every triangle, plus the shadow casters' copy; then the per-pixel sums of the sample passes.
    return triangles * 2 * (5 * 3 * sizeof(Real) + 8) + std::uint64_t(s.width) * s.height * 3 * sizeof(Real);
  }

  void build(const FlatScene& scene) override {
    const auto t0 = std::chrono::steady_clock::now();
    m_scene = &scene;
    m_isect.emplace(scene);
    m_variant = featureVariant(analyzeScene(scene), m_options.specialize);
    m_buildSeconds = secondsSince(t0);
  }

  std::vector<RayRecord> tracePixel(const RenderSettings& settings, std::uint32_t x, std::uint32_t y,
                                    std::optional<std::uint32_t> sample) override {
    RTB_CHECK(m_scene != nullptr);
    return traceCpuPixel<Real>(*m_scene, *m_isect, settings, m_options.minWeight, x, y, sample);
  }

 protected:
  std::uint32_t renderSamples(const RenderSettings& settings, const ProgressFn& progress, RenderResult& r) override {
    RTB_CHECK(m_scene != nullptr);
    r.cost = makeCostImage(settings, m_options.costImage);
    CostImage* cost = r.cost.empty() ? nullptr : &r.cost;
    return withFeatureVariant(m_variant, [&](auto variant) {
      const WhittedIntegrator<Real, NaiveIntersector<Real, Watertight>, variant.value> integrator(
          *m_scene, *m_isect, settings, m_options.minWeight);
      return renderTiles<Real>(settings, TileGrid::rows(settings), 1, progress, r, integratorTiles(integrator, cost));
    });
  }

 private:
  EngineOptions m_options;
  const FlatScene* m_scene = nullptr;
  std::optional<NaiveIntersector<Real, Watertight>> m_isect;
  unsigned m_variant = features::kAll;
};

}  // namespace

std::unique_ptr<Engine> makeNaiveEngine(const EngineOptions& options) {
  if (options.doublePrecision) {
    if (options.watertight) return std::make_unique<NaiveEngine<double, true>>(options);
    return std::make_unique<NaiveEngine<double, false>>(options);
  }
  if (options.watertight) return std::make_unique<NaiveEngine<float, true>>(options);
  return std::make_unique<NaiveEngine<float, false>>(options);
}

}  // namespace rtb
