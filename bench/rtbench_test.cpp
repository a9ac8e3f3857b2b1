// rtbench end to end, as a subprocess on tiny sweeps (16x12 images): the CSV it writes, resume
// after SIGKILL, skipping by the time budget, the reference cache; plus the error metrics it
// records against known values.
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

#include "flip.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtb/cost_estimate.h"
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

// Starts rtbench with `args`, its output going to `log`, with `extraEnv` ("NAME=value") added to
// this process's environment. Returns the child's pid.
pid_t start(const std::vector<std::string>& args, const fs::path& log, const std::vector<std::string>& extraEnv = {}) {
  std::vector<std::string> all = {RTBENCH_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> env = extraEnv;
  for (char** e = environ; *e; ++e) env.push_back(*e);
  std::vector<char*> envp;
  for (std::string& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_EQ(rc, 0) << "cannot start " << RTBENCH_EXE;
  return pid;
}

int finish(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int runRtbench(const std::vector<std::string>& args, const fs::path& log, const std::vector<std::string>& env = {}) {
  return finish(start(args, log, env));
}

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

// A point deep enough that its own pilot would take long is predicted from shallower pilots even
// when no shallower point is in the sweep (a resumed sweep has only its unfinished points): naive
// pen-glass at 160x117 depth 16 (a 40x29 pilot of ~0.4 M rays, several seconds) is extrapolated.
TEST(Rtbench, DeepPointsArePredictedFromShallowerPilotsEvenAlone) {
  const fs::path out = tempDir("deep");
  const std::vector<std::string> args = {"--engines", "naive", "--sizes", "160x117", "--depths", "16", "--spp", "1",
                                         "--repetitions", "1", "--min-time", "0", "--max-seconds-per-point", "1",
                                         "--no-reference", "--no-images", "--out", out.string(), "--machine", "m"};
  ASSERT_EQ(runRtbench(args, out / "log.txt"), 0) << readFile(out / "log.txt");
  ResultTable t = readTable(out);
  ASSERT_EQ(t.rows().size(), 1u);
  const Row& r = t.rows().front();
  EXPECT_EQ(r.at("status"), "skipped");
  EXPECT_NE(r.at("note").find("extrapolated from pilots at depths"), std::string::npos) << r.at("note");
  fs::remove_all(out);
}

// The pilot's time is scaled by pixels x spp. That holds on a CPU at a quarter of the size, not on a
// GPU, whose small renders leave it idle: GPU pilots keep the point's size (and its depth and seed).
TEST(Rtbench, GpuPilotsKeepTheFullSizeCpuPilotsAQuarter) {
  rtb::RenderSettings point;
  point.width = 1024, point.height = 747, point.spp = 64, point.maxDepth = 10, point.seed = 9;
  const rtb::RenderSettings cpu = rtb::pilotSettings(point, false);
  EXPECT_EQ(cpu.width, 256u);
  EXPECT_EQ(cpu.height, 186u);
  EXPECT_EQ(cpu.spp, 1u);
  const rtb::RenderSettings gpu = rtb::pilotSettings(point, true);
  EXPECT_EQ(gpu.width, 1024u);
  EXPECT_EQ(gpu.height, 747u);
  EXPECT_EQ(gpu.spp, 1u);
  for (const rtb::RenderSettings& p : {cpu, gpu}) {
    EXPECT_EQ(p.maxDepth, 10u);
    EXPECT_EQ(p.seed, 9u);
  }
  // predictCost pilots at that size and scales by pixels x spp: a full-size pilot by spp alone.
  for (bool full : {false, true}) {
    rtb::PilotSeries series;
    rtb::PilotPolicy policy;
    policy.climb = false;
    policy.fullSize = full;
    std::uint32_t pilotWidth = 0;
    const rtb::CostEstimate e = rtb::predictCost(series, point, policy, [&](const rtb::RenderSettings& ps) {
      pilotWidth = ps.width;
      return rtb::PilotRun{0.5, 1000};
    });
    EXPECT_EQ(pilotWidth, full ? 1024u : 256u);
    const double scale = full ? 64.0 : 64.0 * (1024.0 * 747.0) / (256.0 * 186.0);
    EXPECT_DOUBLE_EQ(e.seconds, 0.5 * scale);
    EXPECT_DOUBLE_EQ(e.rays, 1000 * scale);
  }
  point.width = 8, point.height = 6;  // never below 4x3
  EXPECT_EQ(rtb::pilotSettings(point, false).width, 4u);
  EXPECT_EQ(rtb::pilotSettings(point, false).height, 3u);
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

// The last non-empty line of a log (the one-line error of a refused run).
std::string lastLine(const fs::path& log) {
  std::istringstream in(readFile(log));
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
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

TEST(RtbenchProvenance, CodeVersionCoversShadingIntegratorAndEngineSources) {
  const std::string files = RTBENCH_CODE_VERSION_FILES;
  const fs::path root = RTB_SOURCE_DIR;
  std::vector<fs::path> must = {root / "cpu_tracer/integrator.h", root / "cpu_tracer/naive/naive_engine.cpp",
                                root / "cpu_tracer/embree/embree_engine.cpp", root / "gpu_tracer/vulkan_engine.cpp",
                                root / "gpu_tracer/shaders/integrator.glsl.h", root / "common/src/scene.cpp"};
  for (const auto& e : fs::directory_iterator(root / "common/shading")) must.push_back(e.path());
  for (const fs::path& f : must) {
    if (!fs::exists(f)) continue;  // an engine left out of this build
    EXPECT_NE(files.find(f.lexically_normal().string()), std::string::npos) << f << " is not in the code version";
  }
  EXPECT_EQ(files.find("_test.cpp"), std::string::npos) << "tests do not change images or timings";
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
  args.insert(args.end(), {"--scenes", (scene / "scene.json").string(), "--reference-spp", "2", "--reference-engine", "naive"});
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
  ASSERT_EQ(runRtbench(args, out / "log.txt", {"VK_ICD_FILENAMES=/nonexistent/icd.json",
                                                "VK_DRIVER_FILES=/nonexistent/icd.json"}),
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

TEST(Rtbench, TwoRunsOnOneFolderLoseNoRows) {
  const fs::path out = tempDir("tworuns");
  auto a = tinySweep(out, "0,1");
  a.push_back("--no-reference");
  auto b = tinySweep(out, "2,3");
  b.push_back("--no-reference");
  // B starts, then waits just before it would take the folder lock; A runs from start to end
  // meanwhile; then B goes on. B must not write a table that has lost A's rows.
  const fs::path gate = out / "gate";
  b.insert(b.end(), {"--wait-before-lock", gate.string()});
  const pid_t pb = start(b, out / "logb.txt");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(gate.string() + ".waiting") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(gate.string() + ".waiting")) << readFile(out / "logb.txt");
  ASSERT_EQ(runRtbench(a, out / "loga.txt"), 0) << readFile(out / "loga.txt");
  ASSERT_EQ(readTable(out).rows().size(), 2u);
  writeFileAtomic(gate.string(), "");
  ASSERT_EQ(finish(pb), 0) << readFile(out / "logb.txt");
  EXPECT_EQ(readTable(out).rows().size(), 4u) << readFile(out / "rtbench.csv");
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


// README.md "Hostile input", second round: an unusable --out is one error line (it used to be an
// uncaught std::filesystem::error, i.e. an abort).
TEST(Rtbench, UnusableOutputFoldersAreOneLineErrors) {
  const fs::path d = tempDir("outdir");
  std::ofstream(d / "afile") << "x";
  for (const std::string& out : {(d / "afile" / "sub").string(), std::string()}) {
    auto args = tinySweep(out, "0");
    args.push_back("--no-reference");
    fs::remove(d / "log.txt");
    EXPECT_EQ(runRtbench(args, d / "log.txt"), 1) << "--out '" << out << "': " << readFile(d / "log.txt");
    const std::string log = readFile(d / "log.txt");
    EXPECT_NE(log.find("rtbench: --out"), std::string::npos) << log;
    EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  }
  // An empty folder the user cannot write in (root writes anywhere: run as nobody where we can).
  if (::geteuid() == 0 && ::access("/usr/bin/setpriv", X_OK) == 0) {
    fs::create_directories(d / "ro");
    fs::permissions(d, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                           fs::perms::others_read | fs::perms::others_exec);
    fs::permissions(d / "ro", fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                  fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
    std::string cmd = "/usr/bin/setpriv --reuid=65534 --regid=65534 --clear-groups " + std::string(RTBENCH_EXE);
    auto args = tinySweep(d / "ro", "0");
    args.push_back("--no-reference");
    for (const std::string& a : args) cmd += " '" + a + "'";
    const int status = std::system((cmd + " >" + (d / "ro.log").string() + " 2>&1").c_str());
    const std::string log = readFile(d / "ro.log");
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status << ": " << log;
    EXPECT_NE(log.find("cannot write in folder"), std::string::npos) << log;
    EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  }
  fs::remove_all(d);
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
    if (r.at("scene") == "still-life") ok += r.at("status") == "ok";
    else failed += r.at("status") == "error" && r.at("note").find("camera position is beyond +-1e12") != std::string::npos;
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
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << bad << ": status " << status << ": " << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << bad << ": " << err;
    EXPECT_NE(err.find(bad), std::string::npos) << bad << ": " << err;
    EXPECT_EQ(err.find("terminate"), std::string::npos) << bad << ": " << err;
  }
  fs::remove_all(d);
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
