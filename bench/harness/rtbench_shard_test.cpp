#include "rtbench_shard.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include "rtb/error.h"
#include "rtb/slurm_gpu.h"
#include "rtbench_table.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;

// A sweep of two scenes, three engines (vulkan among them whatever the build), two sizes.
std::vector<Sweep> gridSweeps() {
  Sweep s;
  s.scenes = {"pen-glass", "pen-glass:tess=2"};
  s.engines = {"all"};
  s.sizes = {{32, 24}, {16, 12}};
  s.depths = {0, 1, 3, 10};
  s.spp = {1, 2};
  Sweep ladder;
  ladder.engines = {"embree"};
  ladder.scenes = {"pen-glass:tess=4"};
  ladder.depths = {3};
  ladder.spp = {1};
  return {s, ladder};
}

void expectEveryPointOnce(const Plan& plan, std::uint32_t n) {
  std::map<std::string, int> seen;
  std::size_t counted = 0;
  for (std::uint32_t k = 1; k <= n; ++k) {
    const auto keys = shardKeys(plan, k);
    counted += keys.size();
    for (const std::string& key : keys) seen[key]++;
  }
  EXPECT_EQ(counted, plan.points.size()) << "N=" << n;
  for (const SweepPoint& p : plan.points) EXPECT_EQ(seen[p.settingsKey()], 1) << p.settingsKey() << " N=" << n;
  std::size_t total = 0;
  for (std::size_t c : plan.counts) total += c;
  EXPECT_EQ(total, plan.points.size());
}

TEST(Shard, EveryNFrom1To7CoversEveryPointExactlyOnce) {
  const auto points = planPoints(gridSweeps());
  ASSERT_EQ(points.size(), 2u * 3 * 2 * 4 * 2 + 1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> cost(0.01, 100.0);
  Predictions none, some, all;
  for (std::size_t i = 0; i < points.size(); ++i) {
    all[points[i].settingsKey()] = cost(rng);
    if (i % 3 == 0) some[points[i].settingsKey()] = all[points[i].settingsKey()];
  }
  for (std::uint32_t n = 1; n <= 7; ++n)
    for (const Predictions* p : std::vector<const Predictions*>{&none, &some, &all}) {
      const Plan plan = partition(points, n, *p);
      EXPECT_EQ(plan.balanced, !p->empty());
      for (std::uint32_t s : plan.shard) EXPECT_TRUE(s >= 1 && s <= n);
      expectEveryPointOnce(plan, n);
    }
}

TEST(Shard, APointTravelsWithItsNaiveBaseline) {
  const auto points = planPoints(gridSweeps());
  for (std::uint32_t n : {2u, 5u}) {
    const Plan plan = partition(points, n, {});
    std::map<std::string, std::uint32_t> naiveShard;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (points[i].engine == "naive") naiveShard[points[i].settingsKey()] = plan.shard[i];
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (points[i].scene == "pen-glass:tess=4") continue;  // the ladder has no naive baseline
      SweepPoint b = points[i];
      b.engine = "naive", b.threads = 1;
      ASSERT_TRUE(naiveShard.count(b.settingsKey())) << points[i].settingsKey();
      EXPECT_EQ(plan.shard[i], naiveShard[b.settingsKey()]) << points[i].settingsKey();
    }
  }
}

TEST(Shard, PartitionDependsOnlyOnPointsAndPredictions) {
  // "all" is every known engine, whatever this build has: the partition is the same everywhere.
  const auto points = planPoints(gridSweeps());
  bool vulkan = false;
  for (const SweepPoint& p : points) vulkan |= p.engine == "vulkan";
  EXPECT_TRUE(vulkan);
  Predictions pred;
  for (std::size_t i = 0; i < points.size(); ++i) pred[points[i].settingsKey()] = double(i % 5);  // many ties
  const Plan a = partition(points, 4, pred), b = partition(points, 4, pred);
  EXPECT_EQ(a.shard, b.shard);
  // Stable order: unit i to shard i % N + 1; with 4 shards the first naive points go 1, 2, 3, 4.
  const Plan stable = partition(points, 4, {});
  EXPECT_EQ(stable.shard[0], 1u);
  EXPECT_EQ(stable.shard[1], 2u);
  EXPECT_EQ(stable.shard[2], 3u);
  EXPECT_EQ(stable.shard[3], 4u);
  EXPECT_EQ(stable.shard[4], 1u);
}

TEST(Shard, BalancedPartitionPutsTheLongestAloneAndEvensTheRest) {
  Sweep s;
  s.engines = {"naive"};
  s.depths = {0, 1, 2, 3, 4};
  s.spp = {1};
  const auto points = planPoints({s});
  Predictions pred;
  const double cost[] = {10, 4, 3, 2, 1};
  for (std::size_t i = 0; i < points.size(); ++i) pred[points[i].settingsKey()] = cost[i];
  const Plan plan = partition(points, 2, pred);
  EXPECT_EQ(plan.shard[0], 1u);
  for (std::size_t i = 1; i < 5; ++i) EXPECT_EQ(plan.shard[i], 2u);
  EXPECT_DOUBLE_EQ(plan.totals[0], 10.0);
  EXPECT_DOUBLE_EQ(plan.totals[1], 10.0);
  // A point without prediction costs the median of the known ones (3 s here).
  pred.erase(points[4].settingsKey());
  EXPECT_DOUBLE_EQ(partition(points, 2, pred).fallbackSeconds, 3.5);
}

TEST(Shard, ParsesKOfNAndRefusesTheRest) {
  const ShardSpec s = parseShard("2/4");
  EXPECT_EQ(s.index, 2u);
  EXPECT_EQ(s.count, 4u);
  for (const char* bad : {"0/4", "5/4", "2", "a/b", "2/", "/4", "-1/4", "2/4/1", ""})
    EXPECT_THROW(parseShard(bad), Error) << bad;
}

TEST(Shard, AtMostKMaxShardsAsPlanAllows) {
  EXPECT_EQ(parseShard("100000/100000").count, 100000u);
  EXPECT_THROW(parseShard("1/100001"), Error);
  EXPECT_THROW(parseShard("1/999999"), Error);
}

// The least-loaded shard comes from a heap (n log N, not n N): the partition is the one a scan of
// every shard's load gives, the lower shard among equal loads.
TEST(Shard, HeapPartitionEqualsTheScanOfEveryShard) {
  Sweep s;
  s.engines = {"naive", "embree"};
  s.depths = {0, 1, 2, 3, 4, 5, 6, 7};
  s.spp = {1, 2, 3, 4, 5};
  const auto points = planPoints({s});
  std::mt19937 rng(7);
  Predictions pred;
  for (std::size_t i = 0; i < points.size(); i += 2) pred[points[i].settingsKey()] = double(rng() % 5);
  for (std::uint32_t n : {1u, 2u, 3u, 7u, 64u}) {
    const Plan plan = partition(points, n, pred);
    // The reference: units (a naive point and the points it grades) longest first, each onto the
    // first shard of least load.
    std::map<std::string, double> unitCost;
    std::map<std::string, std::string> unitOfPoint;
    for (std::size_t i = 0; i < points.size(); ++i) {
      SweepPoint b = points[i];
      b.engine = "naive", b.threads = 1;
      unitOfPoint[points[i].settingsKey()] = b.settingsKey();
      unitCost[b.settingsKey()] += plan.predicted[i] >= 0 ? plan.predicted[i] : plan.fallbackSeconds;
    }
    std::vector<std::pair<std::string, double>> units(unitCost.begin(), unitCost.end());
    std::stable_sort(units.begin(), units.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    std::vector<double> load(n, 0.0);
    std::map<std::string, std::uint32_t> shardOf;
    for (const auto& [key, cost] : units) {
      const std::size_t k = std::size_t(std::min_element(load.begin(), load.end()) - load.begin());
      load[k] += cost;
      shardOf[key] = std::uint32_t(k + 1);
    }
    for (std::size_t i = 0; i < points.size(); ++i)
      EXPECT_EQ(plan.shard[i], shardOf[unitOfPoint[points[i].settingsKey()]]) << "N=" << n << " point " << i;
  }
}

TEST(Shard, PredictionsFromAResultsFolderAndFromAPlan) {
  const fs::path dir = fs::temp_directory_path() / ("rtbench_shard_pred_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  ResultTable t;
  t.upsert({{"key", "a"}, {"status", "ok"}, {"time_ms_median", "500"}, {"repetitions", "3"}});
  t.upsert({{"key", "b"}, {"status", "skipped"}, {"predicted_s", "10"}});
  t.upsert({{"key", "c"}, {"status", "error"}});
  t.save((dir / "rtbench.csv").string());
  const Predictions p = loadPredictions(dir.string());
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p.at("a"), 2.0);   // 0.5 s x (3 repetitions + warm-up)
  EXPECT_DOUBLE_EQ(p.at("b"), 40.0);  // no repetitions recorded: 3 assumed

  Sweep s;
  s.engines = {"naive"};
  s.depths = {0, 1};
  s.spp = {1};
  const auto points = planPoints({s});
  const Plan plan = partition(points, 2, {{points[0].settingsKey(), 1.5}});
  { std::ofstream(dir / "plan.json") << planJson(plan, "test"); }
  const Predictions back = loadPredictions((dir / "plan.json").string());
  ASSERT_EQ(back.size(), 1u);
  EXPECT_DOUBLE_EQ(back.at(points[0].settingsKey()), 1.5);
  EXPECT_EQ(partition(points, 2, back).shard, plan.shard);
  const std::string table = planTable(plan);
  EXPECT_NE(table.find("1.500"), std::string::npos) << table;
  EXPECT_NE(table.find("\t-\t"), std::string::npos) << table;
  EXPECT_NE(table.find("# shard 2/2: 1 points"), std::string::npos) << table;

  { std::ofstream(dir / "twice.json") << R"({"points": [{"key": "a", "predicted_s": 1}, {"key": "a"}]})"; }
  EXPECT_THROW(loadPredictions((dir / "twice.json").string()), Error);
  { std::ofstream(dir / "bad.json") << "{\"x\": 1}"; }
  EXPECT_THROW(loadPredictions((dir / "bad.json").string()), Error);
  EXPECT_THROW(loadPredictions((dir / "nothing").string()), Error);
  fs::remove_all(dir);
}

// The plan_file fuzzer's and the hostile trials' finds (bench/harness/fuzz_regressions/plan_file-*): each is
// one rtb::Error naming the file.
TEST(Shard, PlanFileRegressionsAreRejectedCleanly) {
  const fs::path dir = fs::path(RTB_SOURCE_DIR) / "bench" / "harness" / "fuzz_regressions";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("plan_file-", 0) != 0) continue;
    try {
      loadPredictions(e.path().string());
      ADD_FAILURE() << e.path() << " accepted";
    } catch (const Error& err) {
      EXPECT_EQ(std::string(err.what()).rfind(e.path().string() + ": ", 0), 0u) << err.what();
    }
    ++n;
  }
  EXPECT_GE(n, 2);
}

TEST(Shard, AFolderKeepsTheShardItWasStartedWith) {
  const fs::path dir = fs::temp_directory_path() / ("rtbench_shard_rec_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Sweep s;
  s.engines = {"naive"};
  s.depths = {0, 1, 2};
  s.spp = {1};
  const Plan plan = partition(planPoints({s}), 2, {});
  recordShard(dir.string(), {1, 2}, plan, "");
  EXPECT_NO_THROW(recordShard(dir.string(), {1, 2}, plan, ""));  // a requeued task
  EXPECT_THROW(recordShard(dir.string(), {2, 2}, plan, ""), Error);
  EXPECT_THROW(recordShard(dir.string(), {1, 3}, partition(planPoints({s}), 3, {}), ""), Error);
  fs::remove_all(dir);
}

TEST(Shard, TheShardRecordNamesItsPartitionSoAMergeCanTellPartitionsApart) {
  const fs::path dir = fs::temp_directory_path() / ("rtbench_shard_id_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Sweep s;
  s.engines = {"naive"};
  s.depths = {0, 1, 2, 3, 4, 5};
  s.spp = {1};
  const std::vector<SweepPoint> points = planPoints({s});
  const Plan stable = partition(points, 2, {});
  Predictions pred;
  for (std::size_t i = 0; i < points.size(); ++i) pred[points[i].settingsKey()] = i == 0 ? 9.0 : 1.0;
  const Plan balanced = partition(points, 2, pred);  // the 9 s point alone
  ASSERT_NE(stable.shard, balanced.shard);
  auto idOf = [&](const Plan& plan, std::uint32_t k, const std::string& name) {
    recordShard((dir / name).string(), {k, 2}, plan, "");
    std::ifstream in(dir / name / kShardFile);
    return nlohmann::json::parse(in).value("partition_id", std::string());
  };
  const std::string s1 = idOf(stable, 1, "s1"), s2 = idOf(stable, 2, "s2"), b2 = idOf(balanced, 2, "b2");
  EXPECT_EQ(s1.size(), 16u);
  EXPECT_EQ(s1, s2);  // both shards of one partition
  EXPECT_NE(s2, b2);  // shard 2/2 of another
  fs::remove_all(dir);
}

// The Vulkan device of a Slurm task (rtb/slurm_gpu.h, used by the Vulkan engine's device choice).
TEST(SlurmGpu, MapsTheAssignedGpuToAVulkanDeviceIndex) {
  auto with = [](std::map<std::string, std::string> vars) {
    return [vars](const char* name) -> const char* {
      const auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  };
  EXPECT_EQ(assignedVulkanDevice(with({}), 4), -1);                               // not under Slurm
  EXPECT_EQ(assignedVulkanDevice(with({{"CUDA_VISIBLE_DEVICES", "2"}}), 4), -1);  // not from Slurm
  // Devices not hidden: CUDA_VISIBLE_DEVICES holds the node-wide index.
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "2"}, {"CUDA_VISIBLE_DEVICES", "2"}}), 4), 2);
  // Hidden by cgroups: the task's first (only) device, whatever its node-wide index.
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "3"}, {"CUDA_VISIBLE_DEVICES", "0"}}), 1), 0);
  // An srun step's GPUs come before the job's.
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "1,3"}, {"SLURM_STEP_GPUS", "3"}}), 4), 3);
  // No CUDA_VISIBLE_DEVICES (or UUIDs in it): by the count of visible devices.
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "3"}}), 4), 3);
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "3"}}), 1), 0);
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "1"}, {"CUDA_VISIBLE_DEVICES", "GPU-5e1f"}}), 4), 1);
  // An explicit choice wins.
  EXPECT_EQ(assignedVulkanDevice(with({{"SLURM_JOB_GPUS", "3"}, {"RTB_VULKAN_DEVICE", "1"}}), 4), 1);
  EXPECT_EQ(assignedVulkanDevice(with({{"RTB_VULKAN_DEVICE", "0"}}), 2), 0);
}

}  // namespace
}  // namespace rtb::bench
