// rtbench merge on synthetic result folders: de-duplication, conflicts refused (and named) or kept
// newest, references by hash, per-source manifests, missing shards, and the command line.
#include "rtbench_merge.h"

#include <gtest/gtest.h>

#include <cstdio>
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

TEST(Merge, DeduplicatesIdenticalPointsAndKeepsEachSourcesManifest) {
  const fs::path d = tempDir("dedup");
  writeFolder(d / "a", {point("0", "2026-01-01T00:00:01Z"), point("1", "2026-01-01T00:00:02Z")}, "REF", "node-a",
              {{"shard", "1/3"}, {"index", 1}, {"count", 3}, {"keys", {"0", "1"}}});
  // The same point 1 again (a requeued task's rerun, say: other timing), and point 2.
  writeFolder(d / "b", {point("1", "2026-01-01T00:00:09Z", "1.7"), point("2", "2026-01-01T00:00:03Z")}, "REF", "node-b",
              {{"shard", "2/3"}, {"index", 2}, {"count", 3}, {"keys", {"1", "2", "9"}}});
  const MergeReport r = mergeResults({(d / "out").string(), {(d / "a").string(), (d / "b").string()}, false});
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
  ASSERT_EQ(m["sources"].size(), 2u);
  EXPECT_EQ(m["sources"][0]["node"], "node-a");
  EXPECT_EQ(m["sources"][1]["shard"]["shard"], "2/3");
  EXPECT_EQ(m["sources"][0]["commit"], "c0ffee");
  EXPECT_EQ(m["sources"][0]["start"], "2026-01-01T00:00:00Z");
  EXPECT_EQ(m["sources"][0]["end"], "2026-01-01T01:00:00Z");
  EXPECT_EQ(m["machine"], "node-a + node-b");

  // Merging the merge with another folder keeps the original sources, and replaces OUT whole.
  writeFolder(d / "c", {point("3", "2026-01-01T00:00:04Z")}, "REF", "node-c",
              {{"shard", "3/3"}, {"index", 3}, {"count", 3}, {"keys", {"3"}}});
  const MergeReport r2 = mergeResults({(d / "out").string() + "/", {(d / "out").string(), (d / "c").string()}, false});
  EXPECT_EQ(r2.rows, 4u);
  EXPECT_TRUE(r2.missingShards.empty());
  std::ifstream mf2(d / "out" / "manifest.json");
  EXPECT_EQ(json::parse(mf2)["sources"].size(), 3u);
  for (const fs::directory_entry& e : fs::directory_iterator(d))
    EXPECT_EQ(e.path().filename().string().find(".out.merge"), std::string::npos) << "staging left behind";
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

}  // namespace
}  // namespace rtb::bench
