// What a resumed sweep keeps: the rules directly, then rtbench refusing or re-measuring rows of
// another code version, machine, reference or scene content.
#include "rtbench_resume.h"

#include <algorithm>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtb/files.h"
#include "rtbench_test_util.h"

namespace rtb::bench {
namespace {

using nlohmann::json;

SweepPoint point(std::uint32_t depth) {
  SweepPoint p;
  p.scene = "mirror-box", p.engine = "naive", p.width = 16, p.height = 12, p.maxDepth = depth, p.machine = "m1";
  return p;
}

Row rowOf(const SweepPoint& p, const std::string& status = "ok", const std::string& code = "v1",
          const std::string& sceneHash = "s1") {
  return {
      {"key", p.key()}, {"status", status}, {"code_version", code}, {"machine", p.machine}, {"scene_hash", sceneHash}};
}

const std::map<std::string, std::string> kHashes = {{"mirror-box", "s1"}};

TEST(RtbenchResume, RowsOfThisBuildMachineAndSceneAreKept) {
  const std::vector<SweepPoint> points = {point(0), point(1)};
  ResultTable t;
  for (const SweepPoint& p : points) t.upsert(rowOf(p));
  const StaleRows stale = findStaleRows(t, points, kHashes, "v1", "m1");
  EXPECT_TRUE(stale.keys.empty());
  EXPECT_EQ(stale.summary(), "");
}

TEST(RtbenchResume, OtherCodeMachineOrSceneContentMakeARowStaleAndSayHow) {
  const std::vector<SweepPoint> points = {point(0), point(1), point(2)};
  ResultTable t;
  t.upsert(rowOf(points[0], "ok", "v0"));
  t.upsert(rowOf(points[1], "ok", "v1", "s0"));
  t.upsert(rowOf(points[2]));
  const StaleRows stale = findStaleRows(t, points, kHashes, "v1", "m1");
  EXPECT_EQ(stale.keys, (std::vector<std::string>{points[0].key(), points[1].key()}));
  ASSERT_EQ(stale.what.size(), 2u);
  EXPECT_EQ(stale.what[0], "code version v0 (this build: v1)");
  EXPECT_EQ(stale.what[1], "scene content of mirror-box s0 (now: s1)");
  // A scene that did not load (no hash) is not compared.
  EXPECT_EQ(findStaleRows(t, points, {{"mirror-box", ""}}, "v1", "m1").keys.size(), 1u);
  EXPECT_EQ(findStaleRows(t, points, kHashes, "v1", "m2").keys.size(), 3u);
}

TEST(RtbenchResume, OtherReferenceSettingsOfAPointOfThisSweepAreStale) {
  SweepPoint withRef = point(0);
  withRef.reference = RenderSettings{};
  withRef.reference->spp = 64;
  ResultTable t;
  t.upsert(rowOf(point(0)));  // the same settings, recorded without a reference
  const StaleRows stale = findStaleRows(t, {withRef}, kHashes, "v1", "m1");
  ASSERT_EQ(stale.keys.size(), 1u);
  EXPECT_EQ(stale.what.at(0).rfind("reference settings none (this run: ", 0), 0u) << stale.what.at(0);
}

TEST(RtbenchResume, TheSummaryNamesThreeWaysAndCountsTheRest) {
  StaleRows s;
  s.what = {"a", "b", "c", "d", "e"};
  EXPECT_EQ(s.summary(), "a; b; c; and 2 more");
}

TEST(RtbenchResume, PointsWithoutAnOkRowAreToRun) {
  const std::vector<SweepPoint> points = {point(0), point(1), point(2)};
  ResultTable t;
  t.upsert(rowOf(points[0]));
  t.upsert(rowOf(points[1], "error"));
  EXPECT_EQ(pointsToRun(t, points), (std::vector<std::size_t>{1, 2}));
}

// A busy row is done: the sweep that measured it measured it again where it could, and a resume
// that re-ran busy rows could loop on a machine that stays busy.
TEST(RtbenchResume, ABusyRowIsDone) {
  const std::vector<SweepPoint> points = {point(0), point(1)};
  ResultTable t;
  Row busy = rowOf(points[0]);
  busy["busy"] = "yes";
  t.upsert(busy);
  EXPECT_EQ(pointsToRun(t, points), (std::vector<std::size_t>{1}));
}

TEST(RtbenchResume, SkippedPointsTheBudgetStillSkipsAreNotRunAgain) {
  const std::vector<SweepPoint> points = {point(0), point(1), point(2)};
  ResultTable t;
  t.upsert(rowOf(points[0], "skipped"));
  t.upsert(rowOf(points[1], "skipped"));
  const auto onlyFirst = [&](const Row& row, const SweepPoint&) { return row.at("key") == points[0].key(); };
  EXPECT_EQ(pointsToRun(t, points, onlyFirst), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(pointsToRun(t, points), (std::vector<std::size_t>{0, 1, 2}));  // no predicate: all rerun
}

TEST(RtbenchResume, ListedStatusTellsTodoStaleAndTheRowsOwn) {
  const Row ok = rowOf(point(0)), skipped = rowOf(point(0), "skipped"), old = rowOf(point(0), "ok", "v0");
  EXPECT_EQ(listedStatus(nullptr, "v1"), "todo");
  EXPECT_EQ(listedStatus(&ok, "v1"), "ok");
  EXPECT_EQ(listedStatus(&skipped, "v1"), "skipped");
  EXPECT_EQ(listedStatus(&old, "v1"), "stale");
}

// A shard pins the reference engine ("auto" could pick different ones per shard); the key leaves
// it out, so one point has one key however it was run.
TEST(RtbenchResume, AMergedShardFolderResumesUnshardedAndTheOtherWayRound) {
  const fs::path out = tempDir("shardkeys");
  auto sweep = [&](const fs::path& folder, const std::string& shard) {
    auto a = tinySweep(folder, "0,1");
    a.insert(a.end(), {"--reference-spp", "2", "--reference-depth", "2"});
    if (!shard.empty()) a.insert(a.end(), {"--shard", shard});
    return a;
  };
  for (const char* k : {"1", "2"})
    ASSERT_EQ(runRtbench(sweep(out / ("shard" + std::string(k)), std::string(k) + "/2"), out / "log.txt"), 0)
        << readFile(out / "log.txt");
  ASSERT_EQ(runRtbench({"merge", (out / "merged").string(), (out / "shard1").string(), (out / "shard2").string()},
                       out / "log.txt"),
            0)
      << readFile(out / "log.txt");
  auto list = sweep(out / "merged", "");
  list.push_back("--list");
  ASSERT_EQ(runRtbench(list, out / "list1.txt"), 0) << readFile(out / "list1.txt");
  EXPECT_NE(readFile(out / "list1.txt").find("2 points, 2 done, 0 skipped by this budget, 0 to run"), std::string::npos)
      << readFile(out / "list1.txt");

  ASSERT_EQ(runRtbench(sweep(out / "single", ""), out / "log.txt"), 0) << readFile(out / "log.txt");
  list = sweep(out / "single", "1/1");
  list.push_back("--list");
  ASSERT_EQ(runRtbench(list, out / "list2.txt"), 0) << readFile(out / "list2.txt");
  EXPECT_NE(readFile(out / "list2.txt").find("2 points, 2 done, 0 skipped by this budget, 0 to run"), std::string::npos)
      << readFile(out / "list2.txt");
  for (const char* folder : {"single", "merged"}) {
    const std::string engine = readTable(out / folder).rows().front().at("ref_engine");
    EXPECT_TRUE(!engine.empty() && engine != "auto") << folder << ": the engine that rendered it, in its column";
  }
  fs::remove_all(out);
}

TEST(RtbenchResume, AKeyOfAnOlderVersionNamingTheReferenceEngineReadsAsTodays) {
  SweepPoint p = point(0);
  p.reference = RenderSettings{};
  p.reference->spp = 8;
  std::string old = p.key();
  old.insert(old.find(";reference=") + 11, "engine:embree,");
  EXPECT_EQ(currentKey(old), p.key());
  EXPECT_EQ(currentKey(p.key()), p.key());
  EXPECT_EQ(currentKey(point(1).key()), point(1).key());
  // A table read from disk is migrated: its row is found by today's key.
  ResultTable t;
  t.upsert({{"key", old}, {"status", "ok"}});
  const fs::path dir = tempDir("oldkey");
  writeFileAtomic((dir / "rtbench.csv").string(), t.toCsv());
  const ResultTable read = readTable(dir);
  ASSERT_NE(read.find(p.key()), nullptr);
  EXPECT_EQ(read.find(old), nullptr);
  fs::remove_all(dir);
}

TEST(RtbenchProvenance, EveryRowCarriesCommitCodeVersionAndMachineAndEveryRunHasItsEntry) {
  const fs::path out = tempDir("provenance");
  auto args = tinySweep(out, "0");
  args.push_back("--no-reference");
  ASSERT_EQ(runRtbench(args, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  args[5] = "0,1";
  ASSERT_EQ(runRtbench(args, out / "log2.txt"), 0) << readFile(out / "log2.txt");
  const ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) {
    EXPECT_EQ(r.at("machine"), "test-machine");
    EXPECT_GE(r.at("commit").size(), 7u) << r.at("commit");
    EXPECT_EQ(r.at("code_version").size(), 16u) << r.at("code_version");
    EXPECT_EQ(r.at("code_version").find_first_not_of("0123456789abcdef"), std::string::npos);
    EXPECT_NE(r.at("key").find("machine=test-machine"), std::string::npos) << r.at("key");
  }
  const json manifest = json::parse(readFile(out / "manifest.json"));
  EXPECT_FALSE(manifest.contains("git_commit")) << "one commit for the folder is overwritten by every run";
  ASSERT_EQ(manifest["runs"].size(), 2u);
  for (const json& run : manifest["runs"]) {
    EXPECT_EQ(run["commit"], t.rows()[0].at("commit"));
    EXPECT_EQ(run["code_version"], t.rows()[0].at("code_version"));
    EXPECT_TRUE(run.contains("started") && run.contains("finished"));
  }
  EXPECT_EQ(manifest["runs"][0]["points"], 1);
  EXPECT_EQ(manifest["runs"][1]["points"], 2);
  fs::remove_all(out);
}

// A rebuild after a change to a shading, integrator or engine source gives another code version
// (RTBENCH_CODE_VERSION); --code-version-for-testing stands in for that rebuild.
TEST(RtbenchProvenance, ResumeWithAnotherCodeVersionIsRefusedOrRemeasuredNeverMixed) {
  const fs::path out = tempDir("codeversion");
  auto args = tinySweep(out, "0,1");
  args.insert(args.end(), {"--reference-spp", "2", "--reference-depth", "2", "--reference-engine", "naive"});
  auto as = [&](const std::string& version) {
    auto a = args;
    a.insert(a.end(), {"--code-version-for-testing", version});
    return a;
  };
  ASSERT_EQ(runRtbench(as("00000000000000aa"), out / "log1.txt"), 0) << readFile(out / "log1.txt");
  const std::string before = readFile(out / "rtbench.csv");
  const std::string oldRef = readTable(out).rows()[0].at("ref_hash");

  // A new point makes the run want to resume: refused, naming the code versions; nothing written.
  auto more = as("00000000000000bb");
  more[5] = "0,1,2";
  EXPECT_EQ(runRtbench(more, out / "log2.txt"), 1);
  const std::string refusal = lastLine(out / "log2.txt");
  EXPECT_NE(refusal.find("code version 00000000000000aa"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("00000000000000bb"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("--remeasure"), std::string::npos) << refusal;
  EXPECT_EQ(readFile(out / "rtbench.csv"), before);
  auto list = more;
  list.push_back("--list");
  ASSERT_EQ(runRtbench(list, out / "list.txt"), 0);
  EXPECT_NE(readFile(out / "list.txt").find("stale   pen-glass/naive/16x12/spp:1/depth:1"), std::string::npos)
      << readFile(out / "list.txt");
  EXPECT_NE(readFile(out / "list.txt").find("3 points, 0 done"), std::string::npos) << readFile(out / "list.txt");

  // --remeasure measures the old points again, with a reference of the new code version.
  more.push_back("--remeasure");
  ASSERT_EQ(runRtbench(more, out / "log3.txt"), 0) << readFile(out / "log3.txt");
  const ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 3u);
  for (const Row& r : t.rows()) {
    EXPECT_EQ(r.at("code_version"), "00000000000000bb") << r.at("key");
    EXPECT_NE(r.at("ref_hash"), oldRef) << "the reference cache is keyed on the code version";
  }
  EXPECT_NE(readFile(out / "log3.txt").find("rendering the reference"), std::string::npos);
  fs::remove_all(out);
}

TEST(RtbenchProvenance, CodeVersionCoversShadingIntegratorEngineMetricsAndHarnessSources) {
  const std::string files = RTBENCH_CODE_VERSION_FILES;
  const fs::path root = RTB_SOURCE_DIR;
  std::vector<fs::path> must = {root / "cpu_tracer/integrator.h",
                                root / "cpu_tracer/naive/naive_engine.cpp",
                                root / "cpu_tracer/embree/embree_engine.cpp",
                                root / "gpu_tracer/vulkan_engine.cpp",
                                root / "gpu_tracer/shaders/integrator.glsl.h",
                                root / "common/src/scene.cpp",
                                root / "common/src/metrics.cpp",
                                root / "common/src/flip.cpp",
                                root / "bench/harness/rtbench_pilot.cpp",
                                root / "bench/harness/rtbench_point.cpp",
                                root / "bench/harness/rtbench_measure.cpp",
                                root / "bench/harness/rtbench_sweep.cpp",
                                root / "bench/harness/rtbench.cpp"};
  for (const auto& e : fs::directory_iterator(root / "common/shading")) must.push_back(e.path());
  for (const fs::path& f : must) {
    if (!fs::exists(f)) continue;  // an engine left out of this build
    EXPECT_NE(files.find(f.lexically_normal().string()), std::string::npos) << f << " is not in the code version";
  }
  EXPECT_EQ(files.find("_test.cpp"), std::string::npos) << "tests do not change images or timings";
  EXPECT_EQ(files.find("_test_util.h"), std::string::npos) << "nor do their helpers";
}

TEST(RtbenchProvenance, ResumeWithOtherReferenceSettingsOrMachineIsRefused) {
  const fs::path out = tempDir("refsettings");
  auto args = tinySweep(out, "0,1");
  args.insert(args.end(), {"--reference-spp", "2", "--reference-depth", "2", "--reference-engine", "naive"});
  ASSERT_EQ(runRtbench(args, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  const std::string before = readFile(out / "rtbench.csv");

  auto otherRef = args;
  *(std::find(otherRef.begin(), otherRef.end(), "--reference-spp") + 1) = "4";
  EXPECT_EQ(runRtbench(otherRef, out / "log2.txt"), 1);
  EXPECT_NE(lastLine(out / "log2.txt").find("reference"), std::string::npos) << lastLine(out / "log2.txt");
  EXPECT_EQ(readFile(out / "rtbench.csv"), before);

  auto otherMachine = args;
  *(std::find(otherMachine.begin(), otherMachine.end(), "--machine") + 1) = "another-machine";
  EXPECT_EQ(runRtbench(otherMachine, out / "log3.txt"), 1);
  EXPECT_NE(lastLine(out / "log3.txt").find("machine test-machine"), std::string::npos) << lastLine(out / "log3.txt");
  EXPECT_EQ(readFile(out / "rtbench.csv"), before);

  otherRef.push_back("--remeasure");
  ASSERT_EQ(runRtbench(otherRef, out / "log4.txt"), 0) << readFile(out / "log4.txt");
  const ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) EXPECT_EQ(r.at("ref_spp"), "4");
  fs::remove_all(out);
}

TEST(RtbenchProvenance, ACsvTruncatedInsideItsLastFieldIsRefused) {
  const fs::path out = tempDir("truncated");
  auto args = tinySweep(out, "0");
  args[1] = "naive,naive-double";  // the last row is naive-double's: its last field (heatmap_naive) is set
  args.insert(args.end(), {"--reference-spp", "2", "--reference-depth", "2", "--reference-engine", "naive"});
  ASSERT_EQ(runRtbench(args, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  std::string csv = readFile(out / "rtbench.csv");
  ASSERT_TRUE(csv.ends_with(".png\n") || csv.ends_with(".ppm\n")) << csv.substr(csv.size() - 40);
  csv.resize(csv.size() - 3);
  writeFileAtomic((out / "rtbench.csv").string(), csv);
  EXPECT_EQ(runRtbench(args, out / "log2.txt"), 1);
  EXPECT_NE(lastLine(out / "log2.txt").find("truncated"), std::string::npos) << lastLine(out / "log2.txt");
  fs::remove_all(out);
}

TEST(RtbenchProvenance, AManifestOfWrongTypesIsOneClearLine) {
  const fs::path out = tempDir("manifesttypes");
  auto args = tinySweep(out, "0");
  args.push_back("--no-reference");
  for (const char* bad : {R"({"runs": 5})", R"({"engines": "x"})", R"({"references": [1]})", R"([1, 2])"}) {
    SCOPED_TRACE(bad);
    fs::remove_all(out);
    fs::create_directories(out);
    writeFileAtomic((out / "manifest.json").string(), bad);
    EXPECT_EQ(runRtbench(args, out / "log.txt"), 1) << readFile(out / "log.txt");
    EXPECT_NE(lastLine(out / "log.txt").find("manifest.json"), std::string::npos) << readFile(out / "log.txt");
  }
  fs::remove_all(out);
}

}  // namespace
}  // namespace rtb::bench
