// The reference cache: directly, then through rtbench (the CSV, images and manifest it writes, and
// the cache across runs and edits).
#include "rtbench_reference.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtb/flip.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtbench_manifest.h"
#include "rtbench_sweep.h"
#include "rtbench_test_util.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Folder {
  fs::path out = fs::temp_directory_path() / ("rtbench_reference_" + std::to_string(::getpid()));
  Folder() {
    fs::remove_all(out);
    fs::create_directories(out / "reference");
  }
  ~Folder() { fs::remove_all(out); }
};

Image testImage(float v) {
  Image im(4, 3);
  for (std::size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = v * float(i);
  return im;
}

json recordOf(const Image& im) { return {{"engine", "naive"}, {"checksum", imageChecksum(im)}}; }

TEST(RtbenchReference, AStoredReferenceIsFoundByTheNextRunFromItsFolder) {
  Folder f;
  const Image im = testImage(0.1f);
  json manifest = json::object();
  {
    ReferenceCache cache(f.out, manifest);
    cache.store("h1", im, recordOf(im), false);
    EXPECT_EQ(manifest["references"]["h1"]["file"], "reference/h1.pfm");
    EXPECT_TRUE(fs::exists(cache.recordPath("h1")));
  }
  json next = json::object();
  ReferenceCache cache(f.out, next);
  std::string engine;
  const Image* got = cache.find("h1", "mirror-box", engine);
  ASSERT_NE(got, nullptr);
  EXPECT_EQ(got->rgb, im.rgb);
  EXPECT_EQ(engine, "naive");
  EXPECT_TRUE(next["references"]["h1"].contains("last_used"));
  std::string none;
  EXPECT_EQ(cache.find("h2", "mirror-box", none), nullptr);
}

TEST(RtbenchReference, AnAbsentReferenceLeavesNoEntryAndOldNullEntriesAreDropped) {
  Folder f;
  json manifest = {{"references", json::object()}};
  ReferenceCache cache(f.out, manifest);
  std::string engine;
  EXPECT_EQ(cache.find("h2", "mirror-box", engine), nullptr);  // as before a render that then fails
  EXPECT_FALSE(manifest["references"].contains("h2")) << manifest.dump();
  // A folder an earlier build poisoned so: read, its null entry dropped, the others kept.
  const fs::path p = f.out / "manifest.json";
  std::ofstream(p) << R"({"references": {"h2": null, "h3": {"engine": "naive"}}, "runs": []})";
  const json m = readManifest(p.string());
  EXPECT_FALSE(m["references"].contains("h2"));
  EXPECT_EQ(m["references"]["h3"]["engine"], "naive");
}

// Through rtbench: references that fail to be written (no OpenImageIO plugin for their PNG) leave
// a manifest the next run reads, and a run that can write them then succeeds in the same folder.
TEST(Rtbench, ARunWhoseReferencesAllFailedLeavesAFolderTheNextRunAccepts) {
  const fs::path d = tempDir("reffail");
  std::vector<std::string> args = tinySweep(d / "out", "0");
  args.insert(args.end(), {"--scenes", "mirror-box"});
  for (int run = 0; run < 2; ++run) runRtbench(args, d / "failing.log", {"RTB_OIIO_PLUGIN=/nonexistent.so"});
  EXPECT_EQ(readFile(d / "failing.log").find("should be an object"), std::string::npos) << readFile(d / "failing.log");
  const json m = json::parse(readFile(d / "out" / "manifest.json"));
  for (const auto& [hash, entry] : m["references"].items()) EXPECT_TRUE(entry.is_object()) << hash;
  EXPECT_EQ(runRtbench(args, d / "ok.log"), 0) << readFile(d / "ok.log");
  EXPECT_EQ(readTable(d / "out").rows().at(0).at("status"), "ok");
  fs::remove_all(d);
}

TEST(RtbenchReference, AnImageChangedSinceItsRecordIsRenderedAgain) {
  Folder f;
  json manifest = json::object();
  ReferenceCache cache(f.out, manifest);
  const Image im = testImage(0.1f);
  cache.store("h1", im, recordOf(im), false);
  writeImage(testImage(0.2f), cache.imagePath("h1").string());
  ReferenceCache fresh(f.out, manifest);
  std::string engine;
  EXPECT_EQ(fresh.find("h1", "mirror-box", engine), nullptr);
}

TEST(RtbenchReference, ARecordOnlyInTheManifestIsTrustedAndCopiedBeside) {
  Folder f;
  const Image im = testImage(0.3f);
  json manifest = {{"references", {{"h1", recordOf(im)}}}};
  ReferenceCache cache(f.out, manifest);
  writeImage(im, cache.imagePath("h1").string());
  std::string engine;
  ASSERT_NE(cache.find("h1", "mirror-box", engine), nullptr);
  EXPECT_EQ(engine, "naive");
  std::ifstream in(cache.recordPath("h1"));
  ASSERT_TRUE(in);
  EXPECT_EQ(json::parse(in).value("checksum", ""), imageChecksum(im));
}

TEST(RtbenchReference, AnImageWithoutARecordNamingItsEngineIsNotUsed) {
  Folder f;
  const Image im = testImage(0.3f);
  json manifest = {{"references", {{"h1", {{"checksum", imageChecksum(im)}}}}}};
  ReferenceCache cache(f.out, manifest);
  writeImage(im, cache.imagePath("h1").string());
  std::string engine;
  EXPECT_EQ(cache.find("h1", "mirror-box", engine), nullptr);
  EXPECT_FALSE(fs::exists(cache.recordPath("h1")));
}

TEST(RtbenchReference, TheRecordSaysWhatWasRenderedAndByWhom) {
  SweepPoint p;
  p.scene = "mirror-box", p.seed = 7, p.referenceMinWeight = 1e-5f;
  RenderSettings rs;
  rs.width = 4, rs.height = 3, rs.spp = 16, rs.maxDepth = 32;
  p.reference = rs;
  RenderResult r;
  r.engine = "embree", r.image = testImage(0.5f), r.rays.primary = 12;
  const json rec = referenceRecord(p, r, "scenehash", "codever", "commit1");
  EXPECT_EQ(rec["engine"], "embree");
  EXPECT_EQ(rec["spp"], 16);
  EXPECT_EQ(rec["max_depth"], 32);
  EXPECT_EQ(rec["rays_total"], 12);
  EXPECT_EQ(rec["checksum"], imageChecksum(r.image));
  EXPECT_EQ(rec["scene_hash"], "scenehash");
  EXPECT_EQ(rec["code_version"], "codever");
  EXPECT_NE(rec.value("seed_from", "").find("referenceSeed(7)"), std::string::npos);
}

TEST(Rtbench, WritesTheTidyCsvImagesAndManifestAndCachesTheReference) {
  const fs::path out = tempDir("csv");
  auto args = tinySweep(out, "0,2");
  args[1] = "naive,naive-double";
  args.insert(args.end(), {"--reference-spp", "2", "--reference-depth", "4"});
  ASSERT_EQ(runRtbench(args, out / "log1.txt"), 0) << readFile(out / "log1.txt");

  const std::string csv = readFile(out / "rtbench.csv");
  const auto records = ResultTable::parseCsv(csv, "rtbench.csv");
  ASSERT_EQ(records.size(), 5u);
  EXPECT_EQ(records[0], tableColumns());
  const ResultTable t = readTable(out);
  for (const Row& r : t.rows()) {
    SCOPED_TRACE(r.at("key"));
    EXPECT_EQ(r.at("status"), "ok");
    EXPECT_EQ(r.at("machine"), "test-machine");
    EXPECT_EQ(r.at("rays_primary"), std::to_string(16 * 12));
    EXPECT_GT(std::stod(r.at("time_ms_mean")), 0.0);
    EXPECT_GT(std::stod(r.at("mrays_per_s")), 0.0);
    EXPECT_GT(std::stod(r.at("ref_rmse")), 0.0);  // depth <= 2 at 1 spp differs from the reference
    EXPECT_GE(std::stod(r.at("ref_flip")), 0.0);
    EXPECT_LE(std::stod(r.at("ref_flip")), 1.0);
    EXPECT_EQ(r.at("ref_spp"), "2");
    EXPECT_EQ(r.at("ref_depth"), "4");
    EXPECT_TRUE(fs::exists(out / r.at("image")));
    EXPECT_TRUE(fs::exists(out / r.at("heatmap_ref")));
    if (r.at("engine") == "naive-double") {
      // Float vs double precision: tiny differences at most, same rays.
      EXPECT_LT(std::stod(r.at("naive_mean_abs")), 1e-2);
      EXPECT_TRUE(fs::exists(out / r.at("heatmap_naive")));
    } else {
      EXPECT_TRUE(r.at("naive_rmse").empty());
    }
  }
  fs::path gbench;
  for (const auto& e : fs::directory_iterator(out / "gbench")) gbench = e.path();
  EXPECT_EQ(gbench.extension(), ".json");
  const json bench = json::parse(readFile(gbench));
  EXPECT_EQ(bench["benchmarks"].size(), 4u);
  EXPECT_TRUE(bench["benchmarks"][0].contains("Mrays"));

  const json manifest = json::parse(readFile(out / "manifest.json"));
  for (const char* k : {"host", "libraries", "build", "engines", "references", "runs"})
    EXPECT_TRUE(manifest.contains(k)) << k;
  EXPECT_EQ(manifest["build"]["commit"], t.rows()[0].at("commit"));
  EXPECT_EQ(manifest["build"]["code_version"], t.rows()[0].at("code_version"));
  EXPECT_FALSE(manifest["host"]["cpu_model"].get<std::string>().empty());
  ASSERT_EQ(manifest["references"].size(), 1u);
  const std::string hash = manifest["references"].begin().key();
  EXPECT_EQ(hash, t.rows()[0].at("ref_hash"));
  const fs::path refFile = out / "reference" / (hash + ".pfm");
  ASSERT_TRUE(fs::exists(refFile));
  const auto stamp = fs::last_write_time(refFile);

  // A new point at the same reference settings reuses the cached reference image.
  args[5] = "0,1,2";
  ASSERT_EQ(runRtbench(args, out / "log2.txt"), 0) << readFile(out / "log2.txt");
  EXPECT_NE(readFile(out / "log2.txt").find("from the cache"), std::string::npos);
  EXPECT_EQ(fs::last_write_time(refFile), stamp);
  EXPECT_EQ(readTable(out).rows().size(), 6u);

  // A run killed after the reference's files but before the manifest (the window the kill test hit
  // under ASan): the sidecar record restores the entry, so new rows still name the engine.
  const std::string engine = json::parse(readFile(out / "manifest.json"))["references"][hash]["engine"];
  auto forgetReferencesInManifest = [&] {
    json cut = json::parse(readFile(out / "manifest.json"));
    cut["references"] = json::object();
    writeFileAtomic((out / "manifest.json").string(), cut.dump());
  };
  forgetReferencesInManifest();
  args[5] = "0,1,2,3";
  ASSERT_EQ(runRtbench(args, out / "log3.txt"), 0) << readFile(out / "log3.txt");
  EXPECT_NE(readFile(out / "log3.txt").find("from the cache"), std::string::npos);
  EXPECT_EQ(json::parse(readFile(out / "manifest.json"))["references"][hash]["engine"], engine);
  const ResultTable resumed = readTable(out);
  for (const Row& r : resumed.rows()) EXPECT_EQ(r.at("ref_engine"), engine) << r.at("key");

  // A folder from before the sidecar (the record in the manifest only): trusted, sidecar written.
  const fs::path sidecar = out / "reference" / (hash + ".json");
  fs::remove(sidecar);
  args[5] = "0,1,2,3,4";
  ASSERT_EQ(runRtbench(args, out / "log4.txt"), 0) << readFile(out / "log4.txt");
  EXPECT_NE(readFile(out / "log4.txt").find("from the cache"), std::string::npos);
  EXPECT_EQ(json::parse(readFile(sidecar))["engine"], engine);

  // Killed between the image and its sidecar, so no record anywhere: rendered again.
  fs::remove(sidecar);
  forgetReferencesInManifest();
  args[5] = "0,1,2,3,4,5";
  ASSERT_EQ(runRtbench(args, out / "log5.txt"), 0) << readFile(out / "log5.txt");
  EXPECT_NE(readFile(out / "log5.txt").find("rendering the reference"), std::string::npos);
  EXPECT_TRUE(fs::exists(sidecar));
  EXPECT_EQ(readTable(out).rows().size(), 12u);
  fs::remove_all(out);
}

TEST(RtbenchProvenance, AnEditedMeshOfASceneFileIsNotReusedFromTheCache) {
  const fs::path out = tempDir("scenefile");
  const fs::path scene = out / "scene";
  fs::create_directories(scene);
  std::ofstream(scene / "quad.geo") << "1\n4\n0 1 2 3\n-2 0 -2  2 0 -2  2 0 2  -2 0 2\n"
                                    << "0 1 0  0 1 0  0 1 0  0 1 0\n0 0  1 0  1 1  0 1\n";
  std::ofstream(scene / "scene.json") << R"({"camera": {"eye": [0, 2, 4], "target": [0, 0, 0], "fov": 40},
    "materials": {"floor": {"type": "diffuse", "albedo": [0.8, 0.8, 0.8]}},
    "meshes": [{"file": "quad.geo", "material": "floor"}],
    "lights": [{"type": "distant", "direction": [0, -1, -1], "intensity": 2}]})";
  auto args = tinySweep(out, "0");
  args.insert(args.end(),
              {"--scenes", (scene / "scene.json").string(), "--reference-spp", "2", "--reference-engine", "naive"});
  ASSERT_EQ(runRtbench(args, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  const Row first = readTable(out).rows().at(0);
  EXPECT_EQ(first.at("scene_hash").size(), 16u);

  // The mesh named by the scene file changes at the same path: the rows are of another scene now.
  std::ofstream(scene / "quad.geo") << "1\n4\n0 1 2 3\n-2 0 -2  2 0 -2  2 1 2  -2 1 2\n"
                                    << "0 1 0  0 1 0  0 1 0  0 1 0\n0 0  1 0  1 1  0 1\n";
  EXPECT_EQ(runRtbench(args, out / "log2.txt"), 1);
  EXPECT_NE(lastLine(out / "log2.txt").find("scene"), std::string::npos) << lastLine(out / "log2.txt");
  args.push_back("--remeasure");
  ASSERT_EQ(runRtbench(args, out / "log3.txt"), 0) << readFile(out / "log3.txt");
  const Row again = readTable(out).rows().at(0);
  EXPECT_NE(again.at("scene_hash"), first.at("scene_hash"));
  EXPECT_NE(again.at("ref_hash"), first.at("ref_hash"));
  EXPECT_NE(readFile(out / "log3.txt").find("rendering the reference"), std::string::npos);

  // Run again as it was: nothing differs now, nothing to do.
  args.pop_back();
  EXPECT_EQ(runRtbench(args, out / "log4.txt"), 0) << readFile(out / "log4.txt");
  EXPECT_NE(readFile(out / "log4.txt").find("0 to run"), std::string::npos);
  fs::remove_all(out);
}

TEST(RtbenchProvenance, AlteredOrMissingCachedImagesAreRenderedAgainAndSaySo) {
  const fs::path out = tempDir("checksums");
  auto args = tinySweep(out, "0,1");
  args.insert(args.end(), {"--reference-spp", "2", "--reference-depth", "3", "--reference-engine", "naive"});
  ASSERT_EQ(runRtbench(args, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  const ResultTable first = readTable(out);
  ASSERT_EQ(first.rows().size(), 2u);
  const Row& d0 = first.rows()[0];
  const Row& d1 = first.rows()[1];
  for (const Row& r : first.rows()) EXPECT_EQ(r.at("image_checksum").size(), 16u);

  // Random bytes over the reference's pixels; the depth-0 image copied over the depth-1 image; the
  // depth-0 image deleted.
  const fs::path ref = out / "reference" / (d0.at("ref_hash") + ".pfm");
  {
    std::fstream f(ref, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-400, std::ios::end);
    std::mt19937 rng(1);
    for (int i = 0; i < 400; ++i) f.put(char(rng()));
  }
  fs::copy_file(out / d0.at("image"), out / d1.at("image"), fs::copy_options::overwrite_existing);
  fs::remove(out / d0.at("image"));

  args[1] = "naive,naive-double";
  ASSERT_EQ(runRtbench(args, out / "log2.txt"), 0) << readFile(out / "log2.txt");
  const std::string log = readFile(out / "log2.txt");
  EXPECT_NE(log.find("does not match its recorded checksum"), std::string::npos) << log;
  EXPECT_NE(log.find("is missing"), std::string::npos) << log;
  const ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 4u);
  for (const Row& r : t.rows()) {
    if (r.at("engine") != "naive-double") continue;
    SCOPED_TRACE(r.at("key"));
    const Row& naive = r.at("max_depth") == "0" ? d0 : d1;
    EXPECT_TRUE(std::isfinite(std::stod(r.at("ref_rmse"))));
    EXPECT_NEAR(std::stod(r.at("ref_rmse")), std::stod(naive.at("ref_rmse")), 1e-3);
    ASSERT_FALSE(r.at("naive_rmse").empty());
    EXPECT_LT(std::stod(r.at("naive_rmse")), 1e-3);
    EXPECT_EQ(r.at("naive_rays_match"), "yes");
    EXPECT_NE(r.at("note").find("naive image"), std::string::npos) << r.at("note");
  }
  // The naive images are restored, and match the checksums of their rows.
  EXPECT_TRUE(fs::exists(out / d0.at("image")));
  fs::remove_all(out);
}

TEST(Rtbench, TheReferenceDrawsIndependentSamples) {
  const fs::path out = tempDir("refseed");
  // A point at exactly the reference's settings: with the same samples it would be the reference.
  auto args = tinySweep(out, "3");
  args[7] = "2";  // --spp
  args.insert(args.end(), {"--reference-spp", "2", "--reference-depth", "3", "--reference-engine", "naive",
                           "--reference-min-weight", "0"});
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0) << readFile(out / "log.txt");
  const Row r = readTable(out).rows().at(0);
  EXPECT_GT(std::stod(r.at("ref_rmse")), 1e-4) << "the reference repeats the samples of the image it grades";
  EXPECT_NE(r.at("ref_seed"), r.at("seed"));
  const json ref = json::parse(readFile(out / "reference" / (r.at("ref_hash") + ".json")));
  EXPECT_EQ(std::to_string(ref["seed"].get<std::uint32_t>()), r.at("ref_seed"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace rtb::bench
