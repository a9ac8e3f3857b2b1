#include "rtbench_shard.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <queue>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/strict_json.h"
#include "rtbench_engines.h"
#include "rtbench_run.h"
#include "rtbench_table.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", s);
  return buf;
}

// The key of the point that grades a point's engine agreement (itself for naive points).
std::string baselineKey(const SweepPoint& p) {
  SweepPoint n = p;
  n.engine = "naive";
  n.threads = normalizeThreads("naive", p.threads);
  return n.settingsKey();
}

double parseNumber(const std::string& text) {
  if (text.empty()) return -1;
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    return used == text.size() && std::isfinite(v) && v >= 0 ? v : -1;
  } catch (const std::exception&) {
    return -1;
  }
}

}  // namespace

ShardSpec parseShard(const std::string& text) {
  const std::size_t slash = text.find('/');
  auto positive = [&](const std::string& s) -> long {
    if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos) return -1;
    return std::stol(s);
  };
  const long k = slash == std::string::npos ? -1 : positive(text.substr(0, slash));
  const long n = slash == std::string::npos ? -1 : positive(text.substr(slash + 1));
  if (k < 1 || n < 1 || k > n)
    throw Error("--shard " + (text.empty() ? std::string("''") : text) + ": expected K/N with 1 <= K <= N (e.g. 2/4)");
  if (n > long(kMaxShards))
    throw Error("--shard " + text + ": at most " + std::to_string(kMaxShards) + " shards (as `rtbench plan --shards`)");
  return {std::uint32_t(k), std::uint32_t(n)};
}

Predictions loadPredictions(const std::string& path) {
  Predictions out;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    const fs::path table = fs::path(path) / kTableFile;
    if (!fs::exists(table)) throw Error(path + ": no " + std::string(kTableFile) + " to predict point costs from");
    ResultTable t;
    t.load(table.string());
    for (const Row& r : t.rows()) {
      const double reps = parseNumber(r.at("repetitions"));
      const double runs = (reps > 0 ? reps : 3.0) + 1.0;
      if (r.at("status") == "ok") {
        const double ms = parseNumber(r.at("time_ms_median"));
        if (ms >= 0) out[settingsKeyOf(r.at("key"))] = ms * 1e-3 * runs;
      } else if (r.at("status") == "skipped") {
        const double s = parseNumber(r.at("predicted_s"));
        if (s >= 0) out[settingsKeyOf(r.at("key"))] = s * runs;
      }
    }
    return out;
  }
  // A plan may come from another machine: a regular file of bounded size, opened without blocking
  // (a FIFO would wait for a writer forever).
  return parsePlanJson(readTextFile(path, std::uint64_t(1) << 30), path);
}

Predictions parsePlanJson(const std::string& text, const std::string& path) {
  Predictions out;
  std::set<std::string> seen;
  json j;
  try {
    j = parseJsonStrict(text, path);
  } catch (const json::exception&) {
    throw Error(path + ": not valid JSON (expected a plan written by `rtbench plan --json`)");
  }
  if (!j.is_object() || !j.contains("points") || !j["points"].is_array())
    throw Error(path + ": not an rtbench plan (no \"points\" list)");
  for (const json& p : j["points"]) {
    if (!p.is_object() || !p.contains("key") || !p["key"].is_string())
      throw Error(path + ": a point of the plan has no \"key\"");
    // A point twice is a plan edited or spliced by hand: which prediction holds would be a guess.
    const std::string key = settingsKeyOf(p["key"].get<std::string>());
    if (!seen.insert(key).second) throw Error(path + ": point " + key.substr(0, 200) + " appears twice in the plan");
    if (p.contains("predicted_s") && p["predicted_s"].is_number() && p["predicted_s"].get<double>() >= 0)
      out[key] = p["predicted_s"].get<double>();
  }
  return out;
}

std::vector<SweepPoint> planPoints(const std::vector<Sweep>& sweeps) {
  EngineResolver resolver;
  resolver.expand = [](const std::string& spec) {
    if (spec == "all") return defaultEngineSet();  // built or not: every shard plans the same points
    return expandEngineSpec(spec);                 // validates the name; a known engine is kept even if not built
  };
  resolver.normalizeThreads = normalizeThreads;
  return expandSweeps(sweeps, resolver);
}

Plan partition(const std::vector<SweepPoint>& points, std::uint32_t shards, const Predictions& predictions) {
  RTB_CHECK(shards >= 1);
  Plan plan;
  plan.points = points;
  plan.predicted.assign(points.size(), -1.0);
  plan.shard.assign(points.size(), 0);
  plan.totals.assign(shards, 0.0);
  plan.counts.assign(shards, 0);

  // Units: a naive baseline and the points it grades, in order of first appearance.
  std::vector<std::string> unitKeys;
  std::map<std::string, std::size_t> unitOf;
  std::vector<std::vector<std::size_t>> members;
  std::vector<double> known;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string b = baselineKey(points[i]);
    auto [it, added] = unitOf.emplace(b, unitKeys.size());
    if (added) unitKeys.push_back(b), members.emplace_back();
    members[it->second].push_back(i);
    if (auto p = predictions.find(points[i].settingsKey()); p != predictions.end()) {
      plan.predicted[i] = p->second;
      known.push_back(p->second);
    }
  }
  plan.balanced = !known.empty();
  if (plan.balanced) {
    std::sort(known.begin(), known.end());
    const std::size_t k = known.size();
    plan.fallbackSeconds = k % 2 ? known[k / 2] : 0.5 * (known[k / 2 - 1] + known[k / 2]);
  }
  auto cost = [&](std::size_t i) { return plan.predicted[i] >= 0 ? plan.predicted[i] : plan.fallbackSeconds; };

  std::vector<double> unitCost(unitKeys.size(), 0.0);
  for (std::size_t u = 0; u < unitKeys.size(); ++u)
    for (std::size_t i : members[u]) unitCost[u] += cost(i);
  std::vector<std::uint32_t> unitShard(unitKeys.size(), 0);
  if (plan.balanced) {
    std::vector<std::size_t> order(unitKeys.size());
    for (std::size_t u = 0; u < order.size(); ++u) order[u] = u;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      if (unitCost[a] != unitCost[b]) return unitCost[a] > unitCost[b];
      return unitKeys[a] < unitKeys[b];
    });
    // The least-loaded shard from a heap (log N a unit, not N: 10^6 units on 10^5 shards), the lower
    // shard among equal loads, so the result is unique.
    using Load = std::pair<double, std::uint32_t>;
    std::priority_queue<Load, std::vector<Load>, std::greater<Load>> load;
    for (std::uint32_t s = 0; s < shards; ++s) load.push({0.0, s});
    for (std::size_t u : order) {
      const Load least = load.top();
      load.pop();
      load.push({least.first + unitCost[u], least.second});
      unitShard[u] = least.second + 1;
    }
  } else {
    for (std::size_t u = 0; u < unitKeys.size(); ++u) unitShard[u] = std::uint32_t(u % shards + 1);
  }
  for (std::size_t u = 0; u < unitKeys.size(); ++u)
    for (std::size_t i : members[u]) {
      plan.shard[i] = unitShard[u];
      plan.totals[unitShard[u] - 1] += cost(i);
      plan.counts[unitShard[u] - 1]++;
    }
  return plan;
}

std::set<std::string> shardKeys(const Plan& plan, std::uint32_t shard) {
  std::set<std::string> keys;
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    if (plan.shard[i] == shard) keys.insert(plan.points[i].settingsKey());
  return keys;
}

std::string planTable(const Plan& plan) {
  std::ostringstream o;
  o << "index\tkey\tpredicted_s\tshard\n";
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    o << i << "\t" << plan.points[i].key() << "\t" << (plan.predicted[i] >= 0 ? seconds(plan.predicted[i]) : "-")
      << "\t" << plan.shard[i] << "\n";
  o << "# partition: "
    << (plan.balanced ? "balanced by predicted seconds (points without a prediction at the median, " +
                            seconds(plan.fallbackSeconds) + " s)"
                      : "stable order (no predictions)")
    << "\n";
  for (std::size_t s = 0; s < plan.totals.size(); ++s)
    o << "# shard " << s + 1 << "/" << plan.totals.size() << ": " << plan.counts[s] << " points"
      << (plan.balanced ? ", " + seconds(plan.totals[s]) + " s predicted" : "") << "\n";
  return o.str();
}

std::string planJson(const Plan& plan, const std::string& source) {
  json j;
  j["generator"] = "rtbench plan";
  j["shards"] = plan.totals.size();
  j["partition"] = plan.balanced ? "balanced" : "stable";
  j["predictions_from"] = source;
  j["points"] = json::array();
  for (std::size_t i = 0; i < plan.points.size(); ++i) {
    json p = {{"index", i}, {"key", plan.points[i].key()}, {"shard", plan.shard[i]}};
    if (plan.predicted[i] >= 0) p["predicted_s"] = plan.predicted[i];
    j["points"].push_back(p);
  }
  j["totals"] = json::array();
  for (std::size_t s = 0; s < plan.totals.size(); ++s)
    j["totals"].push_back({{"shard", s + 1}, {"points", plan.counts[s]}, {"predicted_s", plan.totals[s]}});
  return j.dump(2) + "\n";
}

int runPlanCommand(int argc, char** argv) {
  CLI::App app{"rtbench plan: the sweep's points, their predicted seconds and the shard each lands in"};
  std::string sweepFile, from, jsonOut;
  int shards = 0;
  app.add_option("sweep", sweepFile, "JSON sweep file")->required()->check(CLI::ExistingFile);
  app.add_option("--shards", shards, "Number of shards")->required()->check(CLI::Range(1, int(kMaxShards)));
  app.add_option("--from", from, "Predicted costs: an earlier results folder or a plan JSON");
  app.add_option("--json", jsonOut, "Also write the plan as JSON (input of --plan)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    const SweepFile file = loadSweepFile(sweepFile);
    const Predictions predictions = from.empty() ? Predictions{} : loadPredictions(from);
    const Plan plan = partition(planPoints(file.sweeps), std::uint32_t(shards), predictions);
    std::cout << planTable(plan);
    if (!jsonOut.empty()) writeFileAtomic(jsonOut, planJson(plan, from));
    return 0;
  } catch (const Error& e) {
    std::cerr << "rtbench plan: " << e.what() << "\n";
    return 1;
  }
}

namespace {

// The whole partition (every point's key and shard, sorted) as 64-bit FNV-1a hex: equal in the
// shard.json of every shard of one partition, different for another sweep, plan or N.
std::string partitionId(const Plan& plan) {
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    lines.push_back(plan.points[i].settingsKey() + "\t" + std::to_string(plan.shard[i]) + "\n");
  std::sort(lines.begin(), lines.end());
  std::uint64_t h = 1469598103934665603ull;
  for (const std::string& l : lines)
    for (unsigned char c : l) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)h);
  return buf;
}

}  // namespace

void recordShard(const std::string& outDir, const ShardSpec& shard, const Plan& plan, const std::string& planSource) {
  const fs::path file = fs::path(outDir) / kShardFile;
  json keys = json::array();
  for (const std::string& k : shardKeys(plan, shard.index)) keys.push_back(k);
  if (fs::exists(file)) {
    json old;
    try {
      old = parseJsonStrict(readTextFile(file.string(), std::uint64_t(1) << 30), file.string());
    } catch (const json::exception&) {
      throw Error(file.string() + ": not valid JSON; move it away to start the shard again");
    }
    if (old.value("shard", "") != shard.label() || old.value("keys", json::array()) != keys)
      throw Error(outDir + ": holds shard " + old.value("shard", std::string("?")) +
                  " of another partition than shard " + shard.label() + " of this sweep; use another --out");
    return;
  }
  fs::create_directories(outDir);
  const json j = {{"shard", shard.label()},
                  {"index", shard.index},
                  {"count", shard.count},
                  {"partition", plan.balanced ? "balanced" : "stable"},
                  {"plan", planSource},
                  {"partition_id", partitionId(plan)},
                  {"keys", keys}};
  writeFileAtomic(file.string(), j.dump(2) + "\n");
}

}  // namespace rtb::bench
