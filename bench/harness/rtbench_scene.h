// The scene a sweep is measuring and the engines built for it, kept while its points run (points
// are ordered by scene) and released when the sweep moves on.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "rtb/render.h"
#include "rtb/scene.h"

namespace rtb::bench {

class MeasuredScene {
 public:
  bool holds(const std::string& spec) const { return m_scene && m_spec == spec; }
  const std::string& spec() const { return m_spec; }
  // Drops the engines and the scene, then loads `spec`. Throws rtb::Error for a scene that does
  // not load (nothing is held then).
  void load(const std::string& spec);
  // The engine of this configuration, created and built for the scene at its first use (counting
  // rays: Engine::setCountRays turns that off per render). Throws rtb::Error as createEngine and
  // Engine::build do.
  Engine& engine(const std::string& spec, std::uint32_t threads, float minWeight = 0.0f);
  const SceneFeatures& features() const { return m_features; }

 private:
  std::string m_spec;
  std::optional<Scene> m_scene;
  FlatScene m_flat;  // read by the engines while they render: they go first
  SceneFeatures m_features;
  std::map<std::string, std::unique_ptr<Engine>> m_engines;
};

}  // namespace rtb::bench
