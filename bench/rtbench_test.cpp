// rtbench end to end, as a subprocess on tiny sweeps (16x12 images): the CSV it writes, resume
// after SIGKILL, skipping by the time budget, the reference cache; plus the error metrics it
// records against known values.
#include <signal.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "flip.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtbench_table.h"

extern char** environ;

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("rtbench_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Starts rtbench with `args`, its output going to `log`. Returns the child's pid.
pid_t start(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> all = {RTBENCH_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_EQ(rc, 0) << "cannot start " << RTBENCH_EXE;
  return pid;
}

int finish(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int runRtbench(const std::vector<std::string>& args, const fs::path& log) { return finish(start(args, log)); }

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

ResultTable readTable(const fs::path& out) {
  ResultTable t;
  t.load((out / "rtbench.csv").string());
  return t;
}

// The points of the tiny sweeps below.
std::vector<std::string> tinySweep(const fs::path& out, const std::string& depths) {
  return {"--engines", "naive", "--sizes", "16x12", "--depths", depths, "--spp", "1", "--repetitions", "1",
          "--min-time", "0", "--max-seconds-per-point", "60", "--out", out.string(), "--machine", "test-machine"};
}

TEST(Rtbench, ResumesAfterSigkillWithoutLosingOrDuplicatingRows) {
  const fs::path out = tempDir("resume");
  auto args = tinySweep(out, "0,1,2,3");
  args.push_back("--no-reference");
  std::vector<std::string> slow = args;
  slow.insert(slow.end(), {"--pause-after-point-ms", "60000"});

  // First run: killed (no chance to clean up) right after its first point is recorded.
  const pid_t pid = start(slow, out / "log1.txt");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int status = 0;
  bool exited = false;
  while (readTable(out).rows().size() < 1 && std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(exited) << readFile(out / "log1.txt");
  kill(pid, SIGKILL);
  EXPECT_EQ(finish(pid), 128 + SIGKILL);
  const ResultTable first = readTable(out);
  ASSERT_EQ(first.rows().size(), 1u) << readFile(out / "log1.txt");
  const Row firstRow = first.rows()[0];
  EXPECT_EQ(firstRow.at("status"), "ok");

  // Re-running the same command measures only what is missing.
  ASSERT_EQ(runRtbench(args, out / "log2.txt"), 0) << readFile(out / "log2.txt");
  const ResultTable done = readTable(out);
  ASSERT_EQ(done.rows().size(), 4u);
  std::set<std::string> keys;
  for (const Row& r : done.rows()) {
    keys.insert(r.at("key"));
    EXPECT_EQ(r.at("status"), "ok");
  }
  EXPECT_EQ(keys.size(), 4u);
  EXPECT_EQ(*done.find(firstRow.at("key")), firstRow);  // untouched, not re-measured
  EXPECT_NE(readFile(out / "log2.txt").find("1 already recorded"), std::string::npos);

  // A third run has nothing to do.
  ASSERT_EQ(runRtbench(args, out / "log3.txt"), 0);
  EXPECT_EQ(readTable(out).rows().size(), 4u);
  const json manifest = json::parse(readFile(out / "manifest.json"));
  ASSERT_EQ(manifest["runs"].size(), 3u);
  EXPECT_FALSE(manifest["runs"][0]["complete"].get<bool>());
  EXPECT_TRUE(manifest["runs"][1]["complete"].get<bool>());
  EXPECT_EQ(manifest["runs"][2]["to_run"].get<int>(), 0);
  fs::remove_all(out);
}

// Columns that hold measured time (or what follows from it) and may differ between two runs.
bool isTimingColumn(const std::string& c) {
  return c == "timestamp" || c == "predicted_s" || c == "iterations" || c == "build_ms" || c == "render_ms" ||
         c == "wall_ms" || c == "mrays_per_s" || c.rfind("time_ms_", 0) == 0;
}

TEST(Rtbench, RepeatedSigintSigtermAndSigkillLoseNothing) {
  // The reference: one uninterrupted run of the sweep.
  const fs::path clean = tempDir("kill_clean"), killed = tempDir("kill_killed");
  auto sweep = [](const fs::path& out) {
    auto a = tinySweep(out, "0,1,2,3,4");
    a[7] = "1,2";  // --spp
    // The reference engine pinned: "auto" picks the fastest by timing, which may differ between the
    // two folders (and so differ in the last digits of every error column).
    a.insert(a.end(), {"--reference-spp", "2", "--reference-depth", "5", "--reference-engine", "naive"});
    return a;
  };
  ASSERT_EQ(runRtbench(sweep(clean), clean / "log.txt"), 0) << readFile(clean / "log.txt");
  const ResultTable expected = readTable(clean);
  ASSERT_EQ(expected.rows().size(), 10u);

  // The same sweep, signalled at random moments until a run gets to finish. The delays grow with
  // each try, so runs get further each time; the seed is printed to replay a failure.
  const unsigned seed = std::random_device{}();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  const int signals[] = {SIGINT, SIGTERM, SIGKILL};
  int interrupted = 0, attempts = 0, exitCode = -1;
  for (; attempts < 40 && exitCode != 0; ++attempts) {
    const pid_t pid = start(sweep(killed), killed / "log.txt");
    const int delayMs = std::uniform_int_distribution<int>(10, 80 + 40 * attempts)(rng);
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(delayMs);
    int status = 0;
    bool exited = false;
    while (std::chrono::steady_clock::now() < until && !(exited = waitpid(pid, &status, WNOHANG) == pid))
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (exited) {
      exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      ASSERT_EQ(exitCode, 0) << readFile(killed / "log.txt");
      break;
    }
    const int sig = signals[attempts % 3];
    kill(pid, sig);
    exitCode = finish(pid);
    if (exitCode == 0) break;  // it finished before the signal landed
    EXPECT_EQ(exitCode, 128 + sig) << readFile(killed / "log.txt");
    ++interrupted;
    // Between runs the folder holds only whole files: the CSV always parses.
    EXPECT_NO_THROW(readTable(killed)) << "after signal " << sig;
  }
  if (exitCode != 0) {
    ASSERT_EQ(runRtbench(sweep(killed), killed / "log.txt"), 0) << readFile(killed / "log.txt");
  }
  std::cout << "interrupted " << interrupted << " times in " << attempts << " runs\n";
  EXPECT_GE(interrupted, 3) << "the signals never landed mid-run: the test proved nothing";
  const std::string log = readFile(killed / "log.txt");
  EXPECT_NE(log.find("rtbench: interrupted; finished points are in"), std::string::npos) << log;

  // The final table: the same points with the same settings, rays and errors, once each.
  const ResultTable got = readTable(killed);
  ASSERT_EQ(got.rows().size(), expected.rows().size());
  for (const Row& want : expected.rows()) {
    const Row* have = got.find(want.at("key"));
    ASSERT_NE(have, nullptr) << want.at("key");
    for (const auto& [column, value] : want) {
      if (isTimingColumn(column)) continue;
      EXPECT_EQ(have->at(column), value) << want.at("key") << " column " << column;
    }
    EXPECT_TRUE(fs::exists(killed / have->at("image")));
  }
  for (const auto& e : fs::recursive_directory_iterator(killed)) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << e.path();
    EXPECT_FALSE(name.ends_with(".partial")) << e.path();
  }
  fs::remove_all(clean);
  fs::remove_all(killed);
}

TEST(Rtbench, RefusesAFolderAnotherRunIsWriting) {
  const fs::path out = tempDir("lock");
  auto slow = tinySweep(out, "0,1");
  slow.insert(slow.end(), {"--no-reference", "--pause-after-point-ms", "60000"});
  const pid_t pid = start(slow, out / "log1.txt");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (readTable(out).rows().empty() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(runRtbench(tinySweep(out, "0,1"), out / "log2.txt"), 1);
  EXPECT_NE(readFile(out / "log2.txt").find("another rtbench is writing this folder"), std::string::npos)
      << readFile(out / "log2.txt");
  kill(pid, SIGTERM);
  EXPECT_EQ(finish(pid), 128 + SIGTERM);
  EXPECT_EQ(readTable(out).rows().size(), 1u);
  fs::remove_all(out);
}

TEST(Rtbench, RecordsPointsOverTheBudgetAsSkippedWithTheirPrediction) {
  const fs::path out = tempDir("budget");
  auto args = tinySweep(out, "0,2");
  args.push_back("--no-reference");
  auto tight = args;
  *(std::find(tight.begin(), tight.end(), "--max-seconds-per-point") + 1) = "0.000000001";
  ASSERT_EQ(runRtbench(tight, out / "log1.txt"), 0) << readFile(out / "log1.txt");
  ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) {
    EXPECT_EQ(r.at("status"), "skipped");
    EXPECT_GT(std::stod(r.at("predicted_s")), 0.0);
    EXPECT_NE(r.at("note").find("predicted"), std::string::npos);
    EXPECT_TRUE(r.at("time_ms_mean").empty());  // nothing invented
    EXPECT_TRUE(r.at("image").empty());
  }
  EXPECT_TRUE(fs::is_empty(out / "images"));

  // With the budget lifted the same points run, replacing their skipped rows.
  ASSERT_EQ(runRtbench(args, out / "log2.txt"), 0) << readFile(out / "log2.txt");
  t = readTable(out);
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) EXPECT_EQ(r.at("status"), "ok");
  fs::remove_all(out);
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
  for (const char* k : {"host", "libraries", "build", "git_commit", "engines", "references", "runs"})
    EXPECT_TRUE(manifest.contains(k)) << k;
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

TEST(Rtbench, ListPrintsPointsWithoutRunning) {
  const fs::path out = tempDir("list");
  auto args = tinySweep(out, "0,1,2");
  args.push_back("--list");
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0);
  const std::string log = readFile(out / "log.txt");
  EXPECT_NE(log.find("todo    pen-glass/naive/16x12/spp:1/depth:2/bias/threads:1"), std::string::npos) << log;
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

// The error measures recorded per point, on images with known answers.
TEST(ErrorMetrics, PsnrAndRmseOfAConstantOffset) {
  Image a(8, 8), b(8, 8);
  for (float& v : b.rgb) v = 0.1f;
  const ImageDiff d = compareImages(a, b);
  EXPECT_NEAR(d.rmse, 0.1, 1e-6);
  EXPECT_NEAR(d.psnr, 20.0, 1e-4);  // 10 log10(1 / 0.01)
  EXPECT_NEAR(d.maxAbs, 0.1, 1e-6);
  EXPECT_NEAR(d.meanAbs, 0.1, 1e-6);
  EXPECT_TRUE(std::isinf(compareImages(a, a).psnr));
  EXPECT_EQ(flipMean(a, a), 0.0);
}

}  // namespace
}  // namespace rtb::bench
