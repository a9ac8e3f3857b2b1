#include "rtbench_output.h"

#include <gtest/gtest.h>

#include <fstream>

#include <unistd.h>

#include "rtb/error.h"
#include "rtbench_sweep.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;

fs::path freshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("rtbench_output_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

void touch(const fs::path& p) { std::ofstream(p) << "x"; }

TEST(RtbenchOutput, CreatesEverySubfolderAndNamesTheOneItCannot) {
  const fs::path out = freshDir("create");
  createOutputFolders(out);
  for (const char* d : {"images", "heatmaps", "reference", "gbench"}) EXPECT_TRUE(fs::is_directory(out / d)) << d;
  touch(out / "file");
  try {
    createOutputFolders(out / "file" / "below");
    FAIL() << "a folder below a file was created";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create folder"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--out"), std::string::npos) << e.what();
  }
  fs::remove_all(out);
}

TEST(RtbenchOutput, TheLockIsExclusiveUntilItsHolderLetsGo) {
  const fs::path out = freshDir("lock");
  fs::create_directories(out);
  const int fd = lockOutputFolder(out);
  ASSERT_GE(fd, 0);
  EXPECT_THROW(lockOutputFolder(out), Error);
  ::close(fd);
  const int again = lockOutputFolder(out);
  EXPECT_GE(again, 0);
  ::close(again);
  fs::remove_all(out);
}

TEST(RtbenchOutput, RemovesTheTempFilesOfCutWritesAndNothingElse) {
  const fs::path out = freshDir("temp");
  createOutputFolders(out);
  touch(out / ".rtbench.csv.tmp12");
  touch(out / "images" / ".a.png.tmp3");
  for (const char* kept : {"rtbench.csv", ".rtbench.lock", "images/a.png", "gbench/benchmark.json", "tmp.txt"})
    touch(out / kept);
  EXPECT_EQ(removeStaleTempFiles(out), 2);
  EXPECT_FALSE(fs::exists(out / ".rtbench.csv.tmp12"));
  EXPECT_FALSE(fs::exists(out / "images" / ".a.png.tmp3"));
  for (const char* kept : {"rtbench.csv", ".rtbench.lock", "images/a.png", "gbench/benchmark.json", "tmp.txt"})
    EXPECT_TRUE(fs::exists(out / kept)) << kept;
  EXPECT_EQ(removeStaleTempFiles(out), 0);
  fs::remove_all(out);
}

TEST(RtbenchOutput, AnImageIsReadBackOnlyWhenItsChecksumMatches) {
  const fs::path out = freshDir("checksum");
  fs::create_directories(out);
  Image a(4, 3);
  a.rgb[5] = 0.5f;
  writeImage(a, (out / "a.pfm").string());
  Image got;
  EXPECT_TRUE(readImageMatching(out / "a.pfm", imageChecksum(a), got));
  EXPECT_EQ(got.rgb, a.rgb);
  Image b = a;
  b.rgb[5] = 0.25f;
  EXPECT_FALSE(readImageMatching(out / "a.pfm", imageChecksum(b), got));
  EXPECT_FALSE(readImageMatching(out / "missing.pfm", imageChecksum(a), got));
  fs::remove_all(out);
}

TEST(RtbenchOutput, ImagesAndHeatmapsGoToTheirFoldersInTheBuildsFormats) {
  const fs::path out = freshDir("writer");
  createOutputFolders(out);
  SweepPoint p;
  p.scene = "cornell", p.engine = "naive", p.width = 4, p.height = 3;
  const ImageWriter writer(out, false, 0.25);
  const Image a(4, 3), b(4, 3);
  RenderResult run;
  run.engine = "naive";
  const std::string rel = writer.writeRender(a, p, run);
  EXPECT_EQ(rel, "images/" + p.fileStem() + ".pfm");
  EXPECT_TRUE(fs::exists(out / rel));
  EXPECT_TRUE(fs::exists(out / "images" / (p.fileStem() + ".ppm")));
  const std::string heat = writer.writeHeatmap(a, b, "x_vs_ref");
  EXPECT_EQ(heat, "heatmaps/x_vs_ref.ppm");
  EXPECT_TRUE(fs::exists(out / heat));
  fs::remove_all(out);
}

}  // namespace
}  // namespace rtb::bench
