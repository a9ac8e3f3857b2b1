// Sharding a sweep over several processes (a Slurm job array, several machines): a deterministic
// partition of the sweep's points, the same on every machine, balanced by predicted cost when a
// plan is given and by a stable order otherwise; and `rtbench plan`, which prints it.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "rtbench_sweep.h"

namespace rtb::bench {

// "K/N": shard K (1-based) of N. Throws rtb::Error naming --shard and the expected form.
struct ShardSpec {
  std::uint32_t index = 1, count = 1;
  std::string label() const { return std::to_string(index) + "/" + std::to_string(count); }
};
ShardSpec parseShard(const std::string& text);
// The most shards of a partition, for --shard and `rtbench plan --shards` alike.
inline constexpr std::uint32_t kMaxShards = 100000;

// Predicted seconds per point, by its settingsKey() (a shard is the same set of points on every
// machine: the row key's machine and reference parts are left out), the whole point: warm-up plus
// repetitions.
using Predictions = std::map<std::string, double>;

// Predictions from a plan JSON written by `rtbench plan --json`, or from an earlier results
// folder (its rtbench.csv): ok rows cost time_ms_median x (repetitions + 1), skipped rows their
// predicted_s x (repetitions + 1) (3 repetitions when the row has none); other rows predict
// nothing. Throws rtb::Error naming the path when it is neither.
Predictions loadPredictions(const std::string& path);
// The plan JSON part of it, from text (`path` names it in errors; the plan_file fuzzer's entry).
Predictions parsePlanJson(const std::string& text, const std::string& path);

// The sweep's points as every machine sees them: "all" is every engine rtbench knows, whether or
// not this build or node has it, so that the partition does not depend on where it is computed.
std::vector<SweepPoint> planPoints(const std::vector<Sweep>& sweeps);

struct Plan {
  std::vector<SweepPoint> points;    // expansion order
  std::vector<double> predicted;     // seconds; < 0: unknown
  std::vector<std::uint32_t> shard;  // 1-based, per point
  std::vector<double> totals;        // predicted seconds per shard (unknown points at the fallback)
  std::vector<std::size_t> counts;   // points per shard
  bool balanced = false;             // by predictions (else the stable order)
  double fallbackSeconds = 0;        // cost assumed for points without a prediction
};

// Partitions the points into `shards` parts. A point travels with its naive baseline (the point
// with engine naive at the same settings, whose image grades the others' agreement), so that a
// shard never lacks the image it compares with. With predictions (any point known), units go
// longest first onto the least-loaded shard, ties broken by the unit's key and the lower shard;
// points without a prediction cost the median of the known ones. Without predictions, unit i (in
// expansion order) goes to shard i % N + 1.
Plan partition(const std::vector<SweepPoint>& points, std::uint32_t shards, const Predictions& predictions);

// The settingsKey()s of one shard's points.
std::set<std::string> shardKeys(const Plan& plan, std::uint32_t shard);

// The plan as a table (index, key, predicted s or "-", shard; then per-shard totals) and as JSON.
std::string planTable(const Plan& plan);
std::string planJson(const Plan& plan, const std::string& source);

// `rtbench plan SWEEP --shards N [--from RESULTS_DIR|PLAN.json] [--json FILE]`: argv[0] is "plan".
// Returns the exit code (2: malformed command line, 1: user error).
int runPlanCommand(int argc, char** argv);

// Writes OUT/shard.json (which shard of which partition the folder holds, and its point keys), or
// checks that an existing one describes the same shard. Throws rtb::Error when the folder holds
// another shard or another partition.
void recordShard(const std::string& outDir, const ShardSpec& shard, const Plan& plan, const std::string& planSource);
inline constexpr const char* kShardFile = "shard.json";

}  // namespace rtb::bench
