#include "rtbench_scene.h"

#include "rtb/scene_loaders.h"
#include "rtbench_engines.h"
#include "rtbench_table.h"

namespace rtb::bench {

void MeasuredScene::load(const std::string& spec) {
  m_engines.clear();
  m_scene.reset();
  m_scene = loadScene(spec);
  m_spec = spec;
  m_flat = flatten(*m_scene);
  m_features = analyzeScene(*m_scene);
}

Engine& MeasuredScene::engine(const std::string& spec, std::uint32_t threads, float minWeight) {
  const std::string key = spec + "|" + std::to_string(threads) + "|" + csvNumber(minWeight, 9);
  auto it = m_engines.find(key);
  if (it == m_engines.end()) {
    std::unique_ptr<Engine> e = createEngine(spec, threads, true, minWeight);
    e->build(m_flat);
    it = m_engines.emplace(key, std::move(e)).first;
  }
  return *it->second;
}

}  // namespace rtb::bench
