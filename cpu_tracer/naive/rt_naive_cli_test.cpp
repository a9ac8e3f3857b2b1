// rt-naive's command line (common/src/cli.cpp, run through the binary): bad input, outputs, flags.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "rtb/image.h"

namespace rtb {
namespace {

// The CLI: bad input gets one line naming the problem and a non-zero exit, and no output file;
// good input writes the image and the stats. One row per line of docs/robustness.md's table.
struct CliRun {
  int code;
  std::string err;
};
CliRun runShell(const std::string& cmd) {
  const std::string errFile =
      (std::filesystem::temp_directory_path() / ("rtb_cli_" + std::to_string(::getpid()) + ".err")).string();
  const std::string full = "bash -c '" + cmd + "' 2>" + errFile;
  const int status = std::system(full.c_str());
  std::ifstream f(errFile);
  std::string err((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, err};
}
CliRun runNaive(const std::string& args) { return runShell(std::string(RTB_NAIVE_BIN) + " " + args); }

std::string hostileDir() {
  const auto d = std::filesystem::temp_directory_path() / ("rtb_hostile_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d.string();
}

void write(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string jsonScene(const std::string& meshFile, const std::string& extra = "", const std::string& material = "{}") {
  return R"({"camera": {"eye": [0, 1, 5], "target": [0, 0, 0]}, "materials": {"m": )" + material +
         R"(}, "meshes": [{"file": ")" + meshFile + R"(", "material": "m"}])" + extra + "}";
}

TEST(RtNaive, HostileInputTable) {
  const std::string d = hostileDir();
  const std::string quad = "1 4 0 1 2 3  0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 1 1 0 1";
  write(d + "/quad.geo", quad);
  write(d + "/truncated.geo", quad.substr(0, 30));
  std::string garbage;
  for (int k = 0; k < 4096; ++k) garbage.push_back(char((k * 7919 + 13) & 0xff));
  write(d + "/garbage.geo", garbage);
  write(d + "/garbage.json", garbage);
  write(d + "/garbage.obj", garbage);
  write(d + "/count31.geo", "2147483648 3 0 1 2");
  write(d + "/negative.geo", "-3 3 0 1 2");
  write(d + "/index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  write(d + "/nan.geo", "1 3 0 1 2  0 0 0 1 nan 0 0 1 0  0 0 1 0 0 1 0 0 1  0 0 1 0 0 1");
  write(d + "/inf-normal.geo", "1 3 0 1 2  0 0 0 1 0 0 0 1 0  0 0 inf 0 0 1 0 0 1  0 0 1 0 0 1");
  write(d + "/huge.geo", "1 3 0 1 2  0 0 0 1e30 0 0 0 1e30 0  0 0 1 0 0 1 0 0 1  0 0 1 0 0 1");
  write(d + "/degenerate.geo",
        "2 3 3 0 1 2 0 0 0  0 0 0 1 0 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 0 1 0 0 1 0 0 1");
  write(d + "/ior.json", jsonScene("quad.geo", "", R"({"type": "dielectric", "ior": 1e999})"));
  write(d + "/ior-text.json", jsonScene("quad.geo", "", R"({"type": "dielectric", "ior": "nan"})"));
  write(d + "/light.json", jsonScene("quad.geo", R"(, "lights": [{"direction": [0, -1, 0], "intensity": 1e999}])"));
  write(d + "/nomesh.json",
        R"({"camera": {"eye": [0, 1, 5], "target": [0, 0, 0]}, "materials": {"m": {}}, "meshes": []})");
  write(d + "/nocamera.json", R"({"materials": {"m": {}}, "meshes": [{"file": "quad.geo", "material": "m"}]})");
  write(d + "/nolight.json", jsonScene("quad.geo"));
  const std::string out = d + "/out.pfm";
  struct Row {
    std::string args;
    int code;
    std::string expect;  // in the one error line (empty: success)
  } rows[] = {
      {"--scene " + d + "/truncated.geo", 1, "too short"},
      {"--scene " + d + "/garbage.geo", 1, "not a text file (NUL byte at offset"},
      {"--scene " + d + "/garbage.json", 1, "not a text file (NUL byte at offset"},
      {"--scene " + d + "/garbage.obj", 1, "garbage.obj"},
      {"--scene " + d + "/count31.geo", 1, "exceeds what the file holds"},
      {"--scene " + d + "/negative.geo", 1, "must be positive"},
      {"--scene " + d + "/index.obj", 1, "out of range"},
      {"--scene " + d + "/nan.geo", 1, "must be finite"},
      {"--scene " + d + "/inf-normal.geo", 1, "must be finite"},
      {"--scene " + d + "/huge.geo", 1, "beyond +-1e12"},
      {"--scene " + d + "/degenerate.geo", 0, ""},
      {"--scene " + d + "/ior.json", 1, "number overflow"},
      {"--scene " + d + "/ior-text.json", 1, "expected a number"},
      {"--scene " + d + "/light.json", 1, "number overflow"},
      {"--scene " + d + "/nomesh.json", 1, "non-empty array"},
      {"--scene " + d + "/nocamera.json", 1, "camera: missing"},
      {"--scene " + d + "/nolight.json", 0, ""},
      {"--width 0", 1, "resolution"},
      {"--width 1 --height 1", 0, ""},
      {"--width 100000 --height 100000", 1, "resolution"},
      {"--spp 0", 1, "spp"},
      {"--spp 2147483648", 1, "spp"},
      {"--depth -1", 2, "--depth"},
      {"--depth 1000000", 1, "depth"},
      {"--no-such-flag", 2, "--no-such-flag"},
      {"--out /no/such/folder/x.pfm", 1, "does not exist"},
      {"--scene pen-glass:tess=4 --max-memory 1", 1, "allowed by --max-memory"},
  };
  for (const Row& r : rows) {
    std::filesystem::remove(out);
    const CliRun run =
        runNaive((r.args.find("--width") == std::string::npos ? r.args + " --width 8 --height 6" : r.args) +
                 (r.args.find("--depth") == std::string::npos ? " --depth 2" : "") +
                 (r.args.find("--out") == std::string::npos ? " --out " + out : "") + " --quiet");
    EXPECT_EQ(run.code, r.code) << r.args << ": " << run.err;
    if (r.code == 0) {
      EXPECT_TRUE(std::filesystem::exists(out)) << r.args;
      EXPECT_EQ(readImage(out).nonFiniteCount(), 0u) << r.args;
      EXPECT_TRUE(run.err.empty()) << r.args << ": " << run.err;
    } else {
      EXPECT_NE(run.err.find(r.expect), std::string::npos) << r.args << ": " << run.err;
      EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << r.args << ": " << run.err;
      EXPECT_FALSE(std::filesystem::exists(out)) << r.args << ": a failed run left its output";
    }
  }
}

// A full disk (here: a file-size limit, which fails writes the same way) gives an error, no
// partial file and no temporary left behind.
TEST(RtNaive, FullDiskLeavesNoPartialFile) {
  const std::string d = hostileDir() + "/full";
  std::filesystem::create_directories(d);
  const CliRun run = runShell("ulimit -f 4; " + std::string(RTB_NAIVE_BIN) +
                              " --scene still-life --width 200 --height 150 --depth 1 --quiet --out " + d + "/big.pfm");
  EXPECT_EQ(run.code, 1) << run.err;
  EXPECT_NE(run.err.find("write failed"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
  EXPECT_TRUE(std::filesystem::is_empty(d)) << "partial or temporary file left in " << d;
}

TEST(RtNaive, WritesImageAndStats) {
  const auto dir = std::filesystem::temp_directory_path() / ("rtb_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const CliRun r = runNaive("--scene still-life --width 24 --height 16 --depth 2 --quiet --out " +
                            (dir / "a.pfm").string() + " --stats " + (dir / "a.json").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const Image img = readImage((dir / "a.pfm").string());
  EXPECT_EQ(img.width, 24u);
  std::ifstream f(dir / "a.json");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(s.find("\"primary\": 384"), std::string::npos) << s;
  EXPECT_EQ(runNaive("--list-scenes").code, 0);
}

// docs/cli.md "Errors and defaults": a flag rt-naive lacks or a near miss says what to use.
TEST(RtNaive, ThreadsIsRefusedWithTheReason) {
  const std::string line =
      "rt-naive: error: --threads: rt-naive is single-threaded by design; use rt-embree --threads N for a "
      "multi-threaded CPU render (see --help)\n";
  for (const char* args : {"--threads 2", "--threads=2", "--spp 1 --threads 4"}) {
    const CliRun r = runNaive(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(r.err, line) << args;
  }
}

TEST(RtNaive, NearMissFlagSuggestsTheRealOne) {
  CliRun r = runNaive("--samples 4");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rt-naive: error: unknown option --samples; did you mean --spp? (see --help)\n");
  r = runNaive("--widht 8");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rt-naive: error: unknown option --widht; did you mean --width? (see --help)\n");
  r = runNaive("--no-such-flag");  // nothing close: CLI11's own words
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "rt-naive: error: The following argument was not expected: --no-such-flag (see --help)\n");
}

TEST(RtNaive, OneSideKeepsTheSceneAspect) {
  const std::string out =
      (std::filesystem::temp_directory_path() / ("rtb_aspect_" + std::to_string(::getpid()) + ".pfm")).string();
  for (const char* side : {"--width 16", "--height 12"}) {  // pen-glass is 1024x747: 16x11.7, 16.4x12
    const CliRun r = runNaive(std::string("--scene pen-glass ") + side + " --depth 0 --quiet --out " + out);
    ASSERT_EQ(r.code, 0) << side << ": " << r.err;
    const Image img = readImage(out);
    EXPECT_EQ(img.width, 16u) << side;
    EXPECT_EQ(img.height, 12u) << side;
  }
  std::filesystem::remove(out);
}

TEST(RtNaive, HelpShowsTheDefaults) {
  const CliRun r = runShell(std::string(RTB_NAIVE_BIN) + " --help 1>&2");
  EXPECT_EQ(r.code, 0);
  for (const char* text :
       {"(jittered; 1 = pixel centre; default: the scene's, 1 for built-ins)",
        "(0 = primary and shadow rays only; default: the scene's, 10 for built-ins)",
        "Offset distance for --offset bias (default: the scene's, 0.001 for built-ins)",
        "(default: the scene's, 1024x747 for built-ins; alone, the height follows the scene's aspect)"})
    EXPECT_NE(r.err.find(text), std::string::npos) << text << "\n" << r.err;
}

}  // namespace
}  // namespace rtb
