// rtbench merge on synthetic result folders: de-duplication, conflicts refused (and named) or kept
// newest, references by hash, per-source manifests, missing shards, and the command line.
#include "rtbench_merge.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtbench_table.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("rtbench_merge_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

Row point(const std::string& key, const std::string& stamp, const std::string& time = "1.5") {
  return {{"key", key},
          {"status", "ok"},
          {"machine", "m"},
          {"timestamp", stamp},
          {"scene", "pen-glass"},
          {"engine", "naive"},
          {"width", "16"},
          {"height", "12"},
          {"spp", "1"},
          {"max_depth", key},
          {"seed", "0"},
          {"ref_hash", "abc"},
          {"time_ms_median", time},
          {"image", "images/p" + key + ".pfm"}};
}

// A results folder with `rows`, an image file per row, a reference and a manifest.
void writeFolder(const fs::path& dir, const std::vector<Row>& rows, const std::string& refBytes,
                 const std::string& host, const json& shard = nullptr) {
  fs::create_directories(dir / "images");
  fs::create_directories(dir / "reference");
  ResultTable t;
  for (const Row& r : rows) {
    t.upsert(r);
    std::ofstream(dir / r.at("image")) << "image of " << r.at("key") << " from " << host;
  }
  t.save((dir / "rtbench.csv").string());
  std::ofstream(dir / "reference" / "abc.pfm") << refBytes;
  const json m = {
      {"generator", "rtbench"},
      {"machine", host},
      {"git_commit", "c0ffee"},
      {"host", {{"hostname", host}}},
      {"runs",
       json::array({{{"started", "2026-01-01T00:00:00Z"}, {"finished", "2026-01-01T01:00:00Z"}, {"complete", true}}})}};
  std::ofstream(dir / "manifest.json") << m.dump(2);
  if (shard.is_object()) std::ofstream(dir / "shard.json") << shard.dump(2);
}

ResultTable readTable(const fs::path& dir) {
  ResultTable t;
  t.load((dir / "rtbench.csv").string());
  return t;
}

// Rewrites a folder's table as rtbench wrote it before the contention columns (its values have no
// commas or quotes to escape).
void dropContentionColumns(const fs::path& csv) {
  std::ifstream in(csv);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  std::string out;
  for (const auto& record : ResultTable::parseCsv(text, csv.string())) {
    std::string line;
    for (std::size_t c = 0; c < record.size(); ++c) {
      const std::string& name = tableColumns()[c];
      bool contention = false;
      for (const ColumnName& n : kContentionColumns) contention = contention || name == n.name;
      if (!contention) line += (line.empty() ? "" : ",") + record[c];
    }
    out += line + "\n";
  }
  std::ofstream(csv) << out;
}

// A folder from before the contention columns merges with one that has them: its rows' contention
// unknown (empty), the other's kept.
TEST(Merge, AFolderWithoutTheContentionColumnsMergesWithTheirValuesUnknown) {
  const fs::path d = tempDir("contention");
  writeFolder(d / "old", {point("0", "2026-01-01T00:00:01Z")}, "REF", "node-a");
  dropContentionColumns(d / "old" / "rtbench.csv");
  Row busy = point("1", "2026-01-01T00:00:02Z");
  busy["busy"] = "yes", busy["cpu_s"] = "0.5";
  writeFolder(d / "new", {busy}, "REF", "node-a");
  const MergeReport r = mergeResults({(d / "out").string(), {(d / "old").string(), (d / "new").string()}, false});
  EXPECT_EQ(r.rows, 2u);
  const ResultTable t = readTable(d / "out");
  ASSERT_EQ(t.rows().size(), 2u);
  EXPECT_EQ(t.find("0")->at("busy"), "");
  EXPECT_EQ(t.find("1")->at("busy"), "yes");
  EXPECT_EQ(t.find("1")->at("cpu_s"), "0.5");
  fs::remove_all(d);
}

TEST(Merge, DeduplicatesIdenticalPointsAndKeepsEachSourcesManifest) {
  const fs::path d = tempDir("dedup");
  const json shard1 = {{"shard", "1/3"}, {"index", 1}, {"count", 3}, {"keys", {"0", "1"}}};
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:01Z"), point("1", "2026-01-01T00:00:02Z")}, "REF", "node-a",
              shard1);
  // Point 1 again (shard 1/3 requeued on another node: other timing), and shard 2/3.
  writeFolder(d / "rerun", {point("1", "2026-01-01T00:00:09Z", "1.7")}, "REF", "node-b", shard1);
  writeFolder(d / "b", {point("2", "2026-01-01T00:00:03Z")}, "REF", "node-b",
              {{"shard", "2/3"}, {"index", 2}, {"count", 3}, {"keys", {"2", "9"}}});
  const MergeReport r =
      mergeResults({(d / "out").string(), {(d / "a").string(), (d / "rerun").string(), (d / "b").string()}, false});
  EXPECT_EQ(r.rows, 3u);
  EXPECT_EQ(r.duplicates, 1u);
  EXPECT_EQ(r.missingShards, std::vector<std::string>{"3/3"});
  EXPECT_EQ(r.missingPoints, std::vector<std::string>{"9"});
  const ResultTable t = readTable(d / "out");
  ASSERT_EQ(t.rows().size(), 3u);
  EXPECT_EQ(t.find("1")->at("time_ms_median"), "1.7");  // the newer of two identical measurements
  for (const Row& row : t.rows()) EXPECT_TRUE(fs::exists(d / "out" / row.at("image"))) << row.at("image");
  std::ifstream img(d / "out" / "images" / "p1.pfm");
  std::string text((std::istreambuf_iterator<char>(img)), {});
  EXPECT_NE(text.find("node-b"), std::string::npos);  // the kept row's own image
  EXPECT_TRUE(fs::exists(d / "out" / "reference" / "abc.pfm"));
  std::ifstream mf(d / "out" / "manifest.json");
  const json m = json::parse(mf);
  EXPECT_EQ(m["generator"], "rtbench merge");
  ASSERT_EQ(m["sources"].size(), 3u);
  EXPECT_EQ(m["sources"][0]["node"], "node-a");
  EXPECT_EQ(m["sources"][2]["shard"]["shard"], "2/3");
  EXPECT_EQ(m["sources"][0]["commit"], "c0ffee");
  EXPECT_EQ(m["sources"][0]["start"], "2026-01-01T00:00:00Z");
  EXPECT_EQ(m["sources"][0]["end"], "2026-01-01T01:00:00Z");
  EXPECT_EQ(m["machine"], "node-a + node-b");

  // A merge is merged like any other folder, into a new OUT, keeping the original sources; an
  // earlier merge as OUT is replaced whole.
  writeFolder(d / "c", {point("3", "2026-01-01T00:00:04Z")}, "REF", "node-c",
              {{"shard", "3/3"}, {"index", 3}, {"count", 3}, {"keys", {"3"}}});
  for (int round = 0; round < 2; ++round) {
    const MergeReport r2 =
        mergeResults({(d / "out2").string() + "/", {(d / "out").string(), (d / "c").string()}, false});
    EXPECT_EQ(r2.rows, 4u);
    EXPECT_TRUE(r2.missingShards.empty());
    std::ifstream mf2(d / "out2" / "manifest.json");
    EXPECT_EQ(json::parse(mf2)["sources"].size(), 4u);
  }
  EXPECT_EQ(readTable(d / "out").rows().size(), 3u);  // the input merge untouched
  for (const fs::directory_entry& e : fs::directory_iterator(d))
    EXPECT_EQ(e.path().filename().string().find(".merge"), std::string::npos) << "staging left behind";
  fs::remove_all(d);
}

TEST(Merge, RefusesAPointMeasuredWithOtherSettingsNamingIt) {
  const fs::path d = tempDir("conflict");
  Row other = point("1", "2026-01-02T00:00:00Z");
  other["ref_hash"] = "def";  // graded against another reference: another measurement
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z"), point("1", "2026-01-01T00:00:00Z")}, "REF", "a");
  writeFolder(d / "b", {other}, "REF", "b");
  try {
    mergeResults({(d / "out").string(), {(d / "a").string(), (d / "b").string()}, false});
    FAIL() << "a conflicting point was merged";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("1 point(s)"), std::string::npos) << msg;
    EXPECT_NE(msg.find("ref_hash abc vs def"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  EXPECT_FALSE(fs::exists(d / "out"));
  const MergeReport r = mergeResults({(d / "out").string(), {(d / "a").string(), (d / "b").string()}, true});
  EXPECT_EQ(r.conflictsResolved, 1u);
  EXPECT_EQ(readTable(d / "out").find("1")->at("ref_hash"), "def");
  fs::remove_all(d);
}

TEST(Merge, RefusesOneReferenceHashWithDifferentPixels) {
  const fs::path d = tempDir("refconflict");
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF-A", "a");
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z")}, "REF-B", "b");
  try {
    mergeResults({(d / "out").string(), {(d / "a").string(), (d / "b").string()}, false});
    FAIL() << "two references of one hash were merged";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reference abc"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(Merge, RefusesToOverwriteAFolderItDidNotWrite) {
  const fs::path d = tempDir("overwrite");
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a");
  writeFolder(d / "sweep", {point("1", "2026-01-01T00:00:00Z")}, "REF", "b");
  EXPECT_THROW(mergeResults({(d / "sweep").string(), {(d / "a").string()}, false}), Error);
  EXPECT_EQ(readTable(d / "sweep").rows().size(), 1u);
  EXPECT_THROW(mergeResults({(d / "out").string(), {(d / "nothing").string()}, false}), Error);
  fs::remove_all(d);
}

int run(const std::string& command, std::string& output) {
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) output.append(buf, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Merge, CommandLineRefusesConflictsInOneLineAndMalformedUseWithTwo) {
  const fs::path d = tempDir("cli");
  Row other = point("1", "2026-01-02T00:00:00Z");
  other["seed"] = "7";
  writeFolder(d / "a", {point("1", "2026-01-01T00:00:00Z")}, "REF", "a");
  writeFolder(d / "b", {other}, "REF", "b");
  std::string out;
  EXPECT_EQ(run(std::string(RTBENCH_EXE) + " merge " + (d / "out").string() + " " + (d / "a").string() + " " +
                    (d / "b").string(),
                out),
            1);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_NE(out.find("rtbench merge: merge refused: 1 point(s)"), std::string::npos) << out;
  EXPECT_NE(out.find("seed 0 vs 7"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run(std::string(RTBENCH_EXE) + " merge " + (d / "out").string(), out), 2) << out;
  out.clear();
  EXPECT_EQ(run(std::string(RTBENCH_EXE) + " --shard 5/4", out), 2) << out;
  EXPECT_NE(out.find("--shard 5/4: expected K/N"), std::string::npos) << out;
  fs::remove_all(d);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// Expects the merge to be refused with a message holding `says`, and OUT not to appear.
void expectRefused(const MergeOptions& opt, const std::string& says) {
  try {
    mergeResults(opt);
    ADD_FAILURE() << "merged; expected a refusal saying: " << says;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
}

TEST(Merge, EveryFileAnInputNamesMustLieInsideIt) {
  const fs::path d = tempDir("escape");
  struct Case {
    std::string column, value, says;
  };
  const std::vector<Case> cases = {
      {"heatmap_ref", "x/../../victim.txt", "climbs out of the folder"},  // x: a symlink two folders deep
      {"heatmap_ref", "../victim.txt", "climbs out of the folder"},
      {"heatmap_naive", (d / "victim.txt").string(), "is an absolute path"},
      {"heatmap_ref", "heatmaps/secret.png", "leads outside the folder"},  // heatmaps: a symlink out
      {"image", "images/p0.pfm", "leads outside the folder"},              // the image: a symlink out
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.column + " = " + c.value);
    fs::remove_all(d);
    fs::create_directories(d / "outside");
    std::ofstream(d / "victim.txt") << "MINE";
    std::ofstream(d / "outside" / "secret.png") << "SECRET";
    Row r = point("0", "2026-01-01T00:00:00Z");
    if (c.column != "image") r[c.column] = c.value;
    writeFolder(d / "a", {r}, "REF", "a");
    std::ofstream(d / "a" / "victim.txt") << "EVIL";
    fs::create_directories(d / "a" / "deep" / "er");
    fs::create_directory_symlink(d / "a" / "deep" / "er", d / "a" / "x");
    fs::create_directory_symlink(d / "outside", d / "a" / "heatmaps");
    if (c.column == "image") {
      fs::remove(d / "a" / "images" / "p0.pfm");
      fs::create_symlink(d / "victim.txt", d / "a" / "images" / "p0.pfm");
    }
    expectRefused({(d / "out").string(), {(d / "a").string()}, false}, c.says);
    EXPECT_NE(slurp(d / "outside" / "secret.png").size(), 0u);
    EXPECT_EQ(slurp(d / "victim.txt"), "MINE");
    EXPECT_FALSE(fs::exists(d / "out"));
  }
  // A symlink that stays inside the folder is followed.
  fs::remove_all(d);
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a");
  fs::rename(d / "a" / "images" / "p0.pfm", d / "a" / "real.pfm");
  fs::create_symlink("../real.pfm", d / "a" / "images" / "p0.pfm");
  mergeResults({(d / "out").string(), {(d / "a").string()}, false});
  EXPECT_EQ(slurp(d / "out" / "images" / "p0.pfm"), "image of 0 from a");
  fs::remove_all(d);
}

TEST(Merge, RefusesOutAmongInsideOrAroundItsInputsAndAltersNoInput) {
  const fs::path d = tempDir("around");
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a");
  mergeResults({(d / "m3").string(), {(d / "a").string()}, false});
  writeFolder(d / "m3" / "gpu-node", {point("5", "2026-01-01T00:00:00Z")}, "REF", "gpu");
  expectRefused({(d / "m3").string(), {(d / "m3").string(), (d / "m3" / "gpu-node").string()}, false}, "is OUT itself");
  expectRefused({(d / "m3").string(), {(d / "m3" / "gpu-node").string()}, false}, "is inside OUT");
  expectRefused({(d / "a" / "sub").string(), {(d / "a").string()}, false}, "is inside the input");
  fs::create_directory_symlink(d / "m3", d / "link");
  expectRefused({(d / "m3").string(), {(d / "link").string()}, false}, "is OUT itself");
  expectRefused({(d / "out").string(), {(d / "a").string(), (d / "a/").string()}, false}, "given twice");
  EXPECT_EQ(readTable(d / "m3" / "gpu-node").rows().size(), 1u);
  EXPECT_EQ(readTable(d / "m3").rows().size(), 1u);
  EXPECT_FALSE(fs::exists(d / "a" / "sub"));
  EXPECT_FALSE(fs::exists(d / "out"));
  fs::remove_all(d);
}

TEST(Merge, ShardsOfDifferentPartitionsAndRowsOutsideTheirShardAreRefused) {
  const fs::path d = tempDir("partitions");
  auto shard = [](int k, int n, const char* partition, std::vector<std::string> keys, const char* id = "") {
    json j = {{"shard", std::to_string(k) + "/" + std::to_string(n)},
              {"index", k},
              {"count", n},
              {"partition", partition},
              {"keys", keys}};
    if (*id) j["partition_id"] = id;
    return j;
  };
  const std::string a = (d / "a").string(), b = (d / "b").string(), out = (d / "out").string();
  // --shard 1/2 --plan P, and --shard 2/2 without it: two partitions of 2.
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a", shard(1, 2, "balanced", {"0", "3"}));
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z")}, "REF", "b", shard(2, 2, "stable", {"1", "2"}));
  expectRefused({out, {a, b}, false}, "shards of different partitions of 2");
  // One kind of partition, but one point in both shards.
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z")}, "REF", "b", shard(2, 2, "balanced", {"1", "3"}));
  expectRefused({out, {a, b}, false}, "point 3 in shard 1 and 2");
  // Recorded partition ids that differ.
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a", shard(1, 2, "stable", {"0"}, "p1"));
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z")}, "REF", "b", shard(2, 2, "stable", {"1"}, "p2"));
  expectRefused({out, {a, b}, false}, "shards of different partitions");
  // A row that is no point of its folder's shard.
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z"), point("7", "2026-01-01T00:00:00Z")}, "REF", "b",
              shard(2, 2, "stable", {"1"}, "p1"));
  expectRefused({out, {a, b}, false}, "row 7 is not a point of its shard 2/2");
  EXPECT_FALSE(fs::exists(d / "out"));
  // The same partition merges, and the partition check reaches the sources of a merged input.
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z")}, "REF", "b", shard(2, 2, "stable", {"1"}, "p1"));
  EXPECT_TRUE(mergeResults({out, {a}, false}).missingShards == std::vector<std::string>{"2/2"});
  writeFolder(d / "c", {point("1", "2026-01-01T00:00:00Z")}, "REF", "c", shard(2, 2, "stable", {"1"}, "p9"));
  expectRefused({(d / "out2").string(), {out, (d / "c").string()}, false}, "shards of different partitions");
  EXPECT_TRUE(mergeResults({(d / "out2").string(), {out, b}, false}).missingShards.empty());
  fs::remove_all(d);
}

TEST(Merge, RefusesMixedCodeVersionsAndOneKeyWithAnotherSceneOrRayCount) {
  const fs::path d = tempDir("versions");
  const std::string a = (d / "a").string(), b = (d / "b").string(), out = (d / "out").string();
  Row r0 = point("0", "2026-01-01T00:00:00Z"), r1 = point("1", "2026-01-01T00:00:00Z");
  r0["code_version"] = "v1";
  r1["code_version"] = "v2";
  writeFolder(d / "a", {r0}, "REF", "a");
  writeFolder(d / "b", {r1}, "REF", "b");
  expectRefused({out, {a, b}, false}, "different code versions: v1 (" + a + "); v2 (" + b + ")");
  expectRefused({out, {a, b}, true}, "different code versions");
  r1 = point("0", "2026-01-02T00:00:00Z");
  r0 = point("0", "2026-01-01T00:00:00Z");
  r0["scene_hash"] = "h1";
  r1["scene_hash"] = "h2";
  r0["rays_total"] = "100";
  r1["rays_total"] = "101";
  writeFolder(d / "a", {r0}, "REF", "a");
  writeFolder(d / "b", {r1}, "REF", "b");
  expectRefused({out, {a, b}, false}, "scene_hash h1 vs h2; rays_total 100 vs 101");
  EXPECT_FALSE(fs::exists(d / "out"));
  fs::remove_all(d);
}

bool waitFor(const fs::path& p) {
  for (int i = 0; i < 3000 && !fs::exists(p); ++i) ::usleep(10000);
  return fs::exists(p);
}

TEST(Merge, HoldsOutsLockSoConcurrentMergesIntoItAreRefused) {
  const fs::path d = tempDir("lock");
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a");
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:00Z")}, "REF", "b");
  const std::string merge = std::string(RTBENCH_EXE) + " merge " + (d / "out").string() + " ";
  // The first holds the lock, waiting just before it replaces OUT.
  ASSERT_EQ(std::system(("(" + merge + (d / "a").string() + " --wait-before-publish " + (d / "go").string() +
                         " >/dev/null 2>&1; echo $? > " + (d / "rc").string() + ") &")
                            .c_str()),
            0);
  ASSERT_TRUE(waitFor(d / "go.waiting"));
  for (const char* other : {"b", "a"}) {
    std::string out;
    EXPECT_EQ(run(merge + (d / other).string(), out), 1) << out;
    EXPECT_NE(out.find("another rtbench merge or run is writing this folder"), std::string::npos) << out;
  }
  std::ofstream(d / "go") << "";
  ASSERT_TRUE(waitFor(d / "rc"));
  ::usleep(100000);
  EXPECT_EQ(slurp(d / "rc"), "0\n");
  ASSERT_EQ(readTable(d / "out").rows().size(), 1u);
  EXPECT_NE(readTable(d / "out").find("0"), nullptr);
  // The lock moved with the folder and is free again.
  EXPECT_TRUE(fs::exists(d / "out" / ".rtbench.lock"));
  std::string out;
  EXPECT_EQ(run(merge + (d / "b").string(), out), 0) << out;
  EXPECT_NE(readTable(d / "out").find("1"), nullptr);
  fs::remove_all(d);
}

TEST(Merge, AFullDiskIsNamedAsSuch) {
  const fs::path d = tempDir("full");
  fs::create_directories(d / "small");
  if (std::system(("mount -t tmpfs -o size=1m tmpfs " + (d / "small").string() + " 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs (needs root)";
  struct Unmount {
    fs::path p;
    ~Unmount() { (void)std::system(("umount " + p.string()).c_str()); }
  } unmount{d / "small"};
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:00Z")}, "REF", "a");
  std::ofstream(d / "a" / "images" / "p0.pfm") << std::string(3 << 20, 'x');
  expectRefused({(d / "small" / "out").string(), {(d / "a").string()}, false}, "No space left on device");
  EXPECT_TRUE(fs::is_empty(d / "small")) << "staging or OUT left behind";
}

}  // namespace
}  // namespace rtb::bench
