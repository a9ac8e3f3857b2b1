#include "rtbench_reference.h"

#include <gtest/gtest.h>

#include <fstream>

#include <unistd.h>

#include "rtbench_sweep.h"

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
  const Image* got = cache.find("h1", "cornell", engine);
  ASSERT_NE(got, nullptr);
  EXPECT_EQ(got->rgb, im.rgb);
  EXPECT_EQ(engine, "naive");
  EXPECT_TRUE(next["references"]["h1"].contains("last_used"));
  std::string none;
  EXPECT_EQ(cache.find("h2", "cornell", none), nullptr);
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
  EXPECT_EQ(fresh.find("h1", "cornell", engine), nullptr);
}

TEST(RtbenchReference, ARecordOnlyInTheManifestIsTrustedAndCopiedBeside) {
  Folder f;
  const Image im = testImage(0.3f);
  json manifest = {{"references", {{"h1", recordOf(im)}}}};
  ReferenceCache cache(f.out, manifest);
  writeImage(im, cache.imagePath("h1").string());
  std::string engine;
  ASSERT_NE(cache.find("h1", "cornell", engine), nullptr);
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
  EXPECT_EQ(cache.find("h1", "cornell", engine), nullptr);
  EXPECT_FALSE(fs::exists(cache.recordPath("h1")));
}

TEST(RtbenchReference, TheRecordSaysWhatWasRenderedAndByWhom) {
  SweepPoint p;
  p.scene = "cornell", p.seed = 7, p.referenceMinWeight = 1e-5f;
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

}  // namespace
}  // namespace rtb::bench
