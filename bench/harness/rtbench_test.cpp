// rtbench end to end, as a subprocess on tiny sweeps (16x12 images): listing, flags and sweep files,
// notes, the Google Benchmark JSON, a point that fails alone; and rt-compare on hostile images.
// (The end-to-end tests of each piece are in that piece's test file.)
#include <signal.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtb/flip.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/cost_estimate.h"
#include "rtbench_table.h"
#include "rtbench_test_util.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(Rtbench, ListPrintsPointsWithoutRunning) {
  const fs::path out = tempDir("list");
  auto args = tinySweep(out, "0,1,2");
  args.push_back("--list");
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0);
  const std::string log = readFile(out / "log.txt");
  EXPECT_NE(log.find("todo    pen-glass/naive/16x12/spp:1/depth:2/bias\n"), std::string::npos) << log;
  EXPECT_NE(log.find("3 points, 0 done"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "rtbench.csv"));
  fs::remove_all(out);
}

TEST(Rtbench, BadFlagsFailWithOneLine) {
  const fs::path out = tempDir("flags");
  EXPECT_NE(runRtbench({"--sizes", "12by4", "--out", out.string()}, out / "log.txt"), 0);
  EXPECT_NE(readFile(out / "log.txt").find("--sizes: expected WIDTHxHEIGHT"), std::string::npos);
  EXPECT_NE(runRtbench({"--engines", "warp-drive", "--out", out.string()}, out / "log.txt"), 0);
  EXPECT_NE(readFile(out / "log.txt").find("unknown engine 'warp-drive'"), std::string::npos);
  fs::remove_all(out);
}

TEST(Rtbench, ASkippedEngineNoteIsFiledUnderItsFullName) {
  const fs::path out = tempDir("notes");
  ASSERT_EQ(runRtbench({"--list-engines"}, out / "engines.txt"), 0);
  if (readFile(out / "engines.txt").find("vulkan:query  (") != std::string::npos ||
      readFile(out / "engines.txt").find("vulkan:query") == std::string::npos)
    GTEST_SKIP() << "this rtbench has no Vulkan engine";
  auto args = tinySweep(out, "0");
  args[1] = "naive,vulkan:query";
  args.push_back("--no-reference");
  // No Vulkan driver: vulkan:query is skipped with a note.
  ASSERT_EQ(runRtbench(args, out / "log.txt",
                       {"VK_ICD_FILENAMES=/nonexistent/icd.json", "VK_DRIVER_FILES=/nonexistent/icd.json"}),
            0)
      << readFile(out / "log.txt");
  const json engines = json::parse(readFile(out / "manifest.json"))["engines"];
  ASSERT_TRUE(engines.contains("vulkan:query")) << engines.dump();
  EXPECT_EQ(engines["vulkan:query"].value("note", "").rfind("skipped", 0), 0u) << engines.dump();
  EXPECT_EQ(engines["vulkan"].value("note", "").find("query"), std::string::npos) << engines.dump();
  fs::remove_all(out);
}

TEST(Rtbench, AnErrorInsideASweepFileExitsOneAndABadFlagTwo) {
  const fs::path out = tempDir("exitcodes");
  writeFileAtomic((out / "bad.json").string(), R"({"depths": "deep"})");
  EXPECT_EQ(runRtbench({"--sweep", (out / "bad.json").string(), "--out", out.string()}, out / "log1.txt"), 1);
  EXPECT_NE(lastLine(out / "log1.txt").find("bad.json: depths"), std::string::npos) << readFile(out / "log1.txt");
  EXPECT_EQ(runRtbench({"--depths", "x", "--out", out.string()}, out / "log2.txt"), 2);
  EXPECT_EQ(runRtbench({"--no-such-flag", "--out", out.string()}, out / "log3.txt"), 2);
  fs::remove_all(out);
}

// A sweep file that is a FIFO is refused at once instead of blocking in open() forever.
TEST(Rtbench, FifoSweepFileIsRefusedWithoutWaiting) {
  const fs::path d = tempDir("fifo");
  ASSERT_EQ(::mkfifo((d / "sweep.json").c_str(), 0644), 0);
  const pid_t pid = start({"--sweep", (d / "sweep.json").string(), "--out", (d / "out").string()}, d / "log.txt");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int status = 0;
  bool exited = false;
  while (!exited && std::chrono::steady_clock::now() < deadline) {
    exited = waitpid(pid, &status, WNOHANG) == pid;
    if (!exited) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  EXPECT_TRUE(exited) << "rtbench blocked on the FIFO";
  const std::string log = readFile(d / "log.txt");
  EXPECT_NE(log.find("a FIFO, not a regular file"), std::string::npos) << log;
  fs::remove_all(d);
}

// The exit status of rtbench `args` if it ends within 20 s; -1 (and killed) if it blocks.
int exitWithin(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = start(args, log);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

// Plans are read as untrusted files too: `--plan FIFO` and `plan --from FIFO` blocked in open().
TEST(Rtbench, FifoPlansAreRefusedWithoutWaiting) {
  const fs::path d = tempDir("fifoplan");
  ASSERT_EQ(::mkfifo((d / "plan.json").c_str(), 0644), 0);
  writeFileAtomic((d / "sweep.json").string(), R"({"engines": "naive", "depths": [0], "spp": [1]})");
  EXPECT_EQ(exitWithin({"--shard", "1/2", "--plan", (d / "plan.json").string(), "--no-reference", "--out",
                        (d / "out").string(), "--list"},
                       d / "log1.txt"),
            1);
  EXPECT_NE(readFile(d / "log1.txt").find("plan.json: is a FIFO, not a regular file"), std::string::npos)
      << readFile(d / "log1.txt");
  EXPECT_EQ(exitWithin({"plan", (d / "sweep.json").string(), "--shards", "2", "--from", (d / "plan.json").string()},
                       d / "log2.txt"),
            1);
  EXPECT_NE(readFile(d / "log2.txt").find("plan.json: is a FIFO, not a regular file"), std::string::npos)
      << readFile(d / "log2.txt");
  fs::remove_all(d);
}

// Flag values are range-checked as the engine CLIs check them (exit 2, nothing run): depth 100000
// overflowed the stack of the recursive integrator; --shard "" ran the whole sweep; --shard took N up
// to 999999 where plan stops at 100000.
TEST(Rtbench, FlagValuesOutOfTheClisRangesAreCommandLineErrors) {
  const fs::path out = tempDir("flagranges");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--depths", "100000"}, "rtbench: --depths: max depth 100000 out of range [0, 1024]"},
      {{"--spp", "1048577"}, "rtbench: --spp: spp 1048577 out of range [1, 1048576]"},
      {{"--threads", "4294967295"}, "rtbench: --threads: thread count 4294967295 out of range [0, 4096]"},
      {{"--depths", "4294967296"}, "rtbench: --depths: expected a non-negative integer, got '4294967296'"},
      {{"--reference-depth", "2000"}, "rtbench: --reference-depth: max depth 2000 out of range [0, 1024]"},
      {{"--sizes", "40000x2"}, "rtbench: --sizes: resolution 40000x2 out of range"},
      {{"--shard", ""}, "rtbench: --shard '': expected K/N with 1 <= K <= N"},
      {{"--shard", "1/100001"}, "rtbench: --shard 1/100001: at most 100000 shards"},
      {{"--shard", "1/2", "--plan", ""}, "rtbench: --plan: empty path"},
  };
  int i = 0;
  for (const auto& [flags, message] : cases) {
    std::vector<std::string> args = {"--engines",  "naive",          "--scenes",
                                     "mirror-box", "--no-reference", "--max-seconds-per-point",
                                     "0",          "--out",          (out / "o").string()};
    for (const char* f : {"--sizes", "--spp"})
      if (flags[0] != f) args.insert(args.end(), {f, f == std::string("--sizes") ? "8x6" : "1"});
    args.insert(args.end(), flags.begin(), flags.end());
    const fs::path log = out / ("log" + std::to_string(i++) + ".txt");
    EXPECT_EQ(runRtbench(args, log), 2) << flags[0] << "\n" << readFile(log);
    EXPECT_EQ(lastLine(log).rfind(message, 0), 0u) << readFile(log);
    EXPECT_FALSE(fs::exists(out / "o" / "rtbench.csv")) << flags[0];
  }
  fs::remove_all(out);
}

// The manifest names the Google Benchmark JSON that exists: rtbench's own, or the user's
// --benchmark_out (which used to leave it naming a file never written).
TEST(Rtbench, ManifestNamesTheBenchmarkJsonThatWasWritten) {
  const fs::path out = tempDir("gbout");
  auto args = tinySweep(out, "0");
  args.push_back("--no-reference");
  args.push_back("--benchmark_out=" + (out / "mine.json").string());
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0) << readFile(out / "log.txt");
  const json m = json::parse(readFile(out / "manifest.json"));
  const std::string named = m["runs"].back().value("benchmark_json", "");
  ASSERT_FALSE(named.empty());
  EXPECT_TRUE(fs::is_regular_file(out / named)) << named;
  EXPECT_TRUE(fs::is_regular_file(out / "mine.json"));
  fs::remove_all(out);
}

// A scene whose camera is beyond the coordinate limit fails its own points; the sweep goes on
// (rt-embree used to die on Embree's ray-validity assertion, taking every later point with it).
TEST(Rtbench, AFarCameraFailsItsPointNotTheSweep) {
  const fs::path out = tempDir("far");
  std::ofstream(out / "quad.geo") << "1 4 0 1 2 3  0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 1 1 0 1";
  std::ofstream(out / "far.json") << R"({"camera": {"eye": [0.5, 0.5, 2e18], "target": [0.5, 0.5, 0]}, "materials": )"
                                     R"({"m": {}}, "meshes": [{"file": "quad.geo", "material": "m"}]})";
  auto args = tinySweep(out / "run", "0");
  *(std::find(args.begin(), args.end(), "--engines") + 1) = "naive,embree";
  args.insert(args.end(), {"--no-reference", "--scenes", (out / "far.json").string() + ",still-life"});
  const int code = runRtbench(args, out / "log.txt");
  const std::string log = readFile(out / "log.txt");
  EXPECT_EQ(code, 1) << log;
  const ResultTable t = readTable(out / "run");
  std::size_t ok = 0, failed = 0;
  for (const Row& r : t.rows()) {
    if (r.at("scene") == "still-life")
      ok += r.at("status") == "ok";
    else
      failed += r.at("status") == "error" && r.at("note").find("camera position is beyond +-1e12") != std::string::npos;
  }
  EXPECT_EQ(failed, t.rows().size() - ok) << log;
  EXPECT_GE(ok, 1u) << log;
  EXPECT_GE(failed, 1u) << log;
  fs::remove_all(out);
}

// rt-compare: images that lie about themselves, or are not files, are one error line (they used
// to be uncaught bad_alloc or ios_failure, or a read past the buffer).
std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}
std::string be32(std::uint32_t v) {
  return {char(v >> 24), char((v >> 16) & 0xff), char((v >> 8) & 0xff), char(v & 0xff)};
}
std::string pngChunk(const std::string& type, const std::string& data) {
  return be32(std::uint32_t(data.size())) + type + data + be32(crc32(type + data));
}
// A PNG whose header claims w x h (colour type, bit depth) over a few bytes of data.
std::string lyingPng(std::uint32_t w, std::uint32_t h, int depth, int colourType) {
  const std::string ihdr = be32(w) + be32(h) + char(depth) + char(colourType) + std::string(3, '\0');
  const std::string idat("\x78\x9c\x63\x00\x00\x00\x01\x00\x01", 9);  // zlib of one zero byte
  return std::string("\x89PNG\r\n\x1a\n", 8) + pngChunk("IHDR", ihdr) + pngChunk("IDAT", idat) + pngChunk("IEND", "");
}

TEST(RtCompare, HostileImagesAreOneLineErrors) {
  const fs::path d = tempDir("compare");
  rtb::Image a(2, 2);
  rtb::writeImage(a, (d / "a.pfm").string());
  std::ofstream(d / "huge.png", std::ios::binary) << lyingPng(65536, 65536, 8, 2);
  std::ofstream(d / "rgba16.png", std::ios::binary) << lyingPng(20000, 20000, 16, 6);
  std::ofstream(d / "scale-at-end.pfm", std::ios::binary) << "PF\n1 1\n-1" << std::string(45, '0');
  fs::create_symlink("/dev/zero", d / "zero.pfm");
  fs::create_directories(d / "dir.pfm");
  const bool oiio = rtb::imageFormatSupported("x.png");
  // Without AddressSanitizer (which reserves terabytes of address space) a 4 GB address-space limit
  // turns an allocation the header asked for into a failure we can see.
#if defined(__SANITIZE_ADDRESS__)
  const std::string limit;
#else
  const std::string limit = "ulimit -v 4000000; ";
#endif
  for (const char* bad : {"huge.png", "rgba16.png", "scale-at-end.pfm", "zero.pfm", "dir.pfm"}) {
    if (std::string(bad).ends_with(".png") && !oiio) continue;
    const std::string cmd = limit + "timeout 60 " + std::string(RT_COMPARE_EXE) + " " + (d / bad).string() + " " +
                            (d / "a.pfm").string() + " 2>" + (d / "err").string() + " >/dev/null";
    const int status = std::system(("bash -c '" + cmd + "'").c_str());
    const std::string err = readFile(d / "err");
    // 4: idiff's "file error" (rt-compare's exit codes are idiff's).
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 4) << bad << ": status " << status << ": " << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << bad << ": " << err;
    EXPECT_NE(err.find(bad), std::string::npos) << bad << ": " << err;
    EXPECT_EQ(err.find("terminate"), std::string::npos) << bad << ": " << err;
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace rtb::bench
