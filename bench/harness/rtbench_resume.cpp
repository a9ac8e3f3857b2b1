#include "rtbench_resume.h"

#include <algorithm>

namespace rtb::bench {

std::string StaleRows::summary() const {
  std::string list;
  for (std::size_t i = 0; i < what.size() && i < 3; ++i) list += (i ? "; " : "") + what[i];
  if (what.size() > 3) list += "; and " + std::to_string(what.size() - 3) + " more";
  return list;
}

StaleRows findStaleRows(const ResultTable& table, const std::vector<SweepPoint>& points,
                        const std::map<std::string, std::string>& sceneHashes, const std::string& codeVersion,
                        const std::string& machine) {
  std::map<std::string, std::size_t> bySettings;
  for (std::size_t i = 0; i < points.size(); ++i) bySettings[points[i].settingsKey()] = i;
  StaleRows stale;
  for (const Row& row : table.rows()) {
    bool bad = false;
    auto mark = [&](const std::string& d) {
      if (std::find(stale.what.begin(), stale.what.end(), d) == stale.what.end()) stale.what.push_back(d);
      bad = true;
    };
    if (row.at("code_version") != codeVersion)
      mark("code version " + row.at("code_version") + " (this build: " + codeVersion + ")");
    if (row.at("machine") != machine) mark("machine " + row.at("machine") + " (this run: " + machine + ")");
    if (auto it = bySettings.find(settingsKeyOf(row.at("key"))); it != bySettings.end()) {
      const SweepPoint& p = points[it->second];
      if (referencePartOf(row.at("key")) != referencePartOf(p.key()))
        mark("reference settings " + referencePartOf(row.at("key")) + " (this run: " + referencePartOf(p.key()) + ")");
      const auto h = sceneHashes.find(p.scene);
      if (h != sceneHashes.end() && !h->second.empty() && row.at("scene_hash") != h->second)
        mark("scene content of " + p.scene + " " + row.at("scene_hash") + " (now: " + h->second + ")");
    }
    if (bad) stale.keys.push_back(row.at("key"));
  }
  return stale;
}

std::vector<std::size_t> pointsToRun(const ResultTable& table, const std::vector<SweepPoint>& points,
                                     const StillSkipped& stillSkipped) {
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Row* row = table.find(points[i].key());
    if (row && row->at("status") == "ok") continue;
    if (row && row->at("status") == "skipped" && stillSkipped && stillSkipped(*row, points[i])) continue;
    todo.push_back(i);
  }
  return todo;
}

std::string listedStatus(const Row* row, const std::string& codeVersion) {
  return !row ? "todo" : row->at("code_version") != codeVersion ? "stale" : row->at("status");
}

}  // namespace rtb::bench
