// The output folder: its pieces directly, then rtbench end to end (a subprocess on tiny sweeps):
// resume after kills and signals, the folder lock, unusable folders.
#include "rtbench_output.h"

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
#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/image.h"
#include "rtb/metrics.h"
#include "rtbench_sweep.h"
#include "rtbench_test_util.h"

namespace rtb::bench {
namespace {

using nlohmann::json;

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

// The interrupt line of a child that installs the handlers for `table` and is sent SIGINT.
std::string interruptLine(const fs::path& table) {
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fds[1], 2);
    installInterruptHandlers(table);
    ::raise(SIGINT);
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string text;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) text.append(buf, std::size_t(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 128 + SIGINT ? text : "exit status " + std::to_string(status);
}

TEST(RtbenchOutput, AnInterruptNamesTheTableOnlyWhenThereIsOne) {
  const fs::path d = freshDir("interrupt");
  fs::create_directories(d);
  const std::string none = interruptLine(d / "rtbench.csv");
  EXPECT_EQ(none.find("finished points are in"), std::string::npos) << none;
  EXPECT_NE(none.find("interrupted before any point was recorded"), std::string::npos) << none;
  touch(d / "rtbench.csv");
  const std::string some = interruptLine(d / "rtbench.csv");
  EXPECT_NE(some.find("finished points are in " + (d / "rtbench.csv").string()), std::string::npos) << some;
  fs::remove_all(d);
}

TEST(RtbenchOutput, APathFromTheFolderMustLeadInsideIt) {
  const fs::path d = freshDir("inside");
  fs::create_directories(d / "f" / "images");
  fs::create_directories(d / "elsewhere");
  fs::create_directory_symlink(d / "elsewhere", d / "f" / "out");
  fs::create_directory_symlink("images", d / "f" / "in");
  const fs::path root = fs::canonical(d / "f");
  fs::path real;
  EXPECT_EQ(pathInsideProblem(root, "images/a.pfm", real), "");
  EXPECT_EQ(real, root / "images" / "a.pfm");
  EXPECT_EQ(pathInsideProblem(root, "in/a.pfm", real), "");  // a symlink that stays inside
  EXPECT_EQ(real, root / "images" / "a.pfm");
  EXPECT_NE(pathInsideProblem(root, "../f/images/a.pfm", real).find("'..'"), std::string::npos);
  EXPECT_NE(pathInsideProblem(root, "/etc/passwd", real).find("absolute"), std::string::npos);
  EXPECT_NE(pathInsideProblem(root, "out/a.pfm", real).find("outside the folder"), std::string::npos);
  fs::remove_all(d);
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
  p.scene = "mirror-box", p.engine = "naive", p.width = 4, p.height = 3;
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

// Columns that hold measured time (or what follows from it, or the load it ran under) and may differ
// between two runs.
bool isTimingColumn(const std::string& c) {
  for (const ColumnName& n : kContentionColumns)
    if (c == n.name) return true;
  return c == "timestamp" || c == "predicted_s" || c == "iterations" || c == "build_ms" || c == "render_ms" ||
         c == "wall_ms" || c == "mrays_per_s" || c.rfind("time_ms_", 0) == 0 || c.rfind("gpu_ms_", 0) == 0;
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
    const fs::path log = killed / "log.txt";
    const std::size_t logStart = fs::exists(log) ? fs::file_size(log) : 0;
    const pid_t pid = start(sweep(killed), log);
    int status = 0;
    bool exited = false;
    // The delay counts from rtbench's line of points to run, printed once its handlers are in: a
    // signal before them (a loaded machine starts it slowly) would test nothing.
    while (readFile(log).find(" to run\n", logStart) == std::string::npos &&
           !(exited = waitpid(pid, &status, WNOHANG) == pid))
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const int delayMs = std::uniform_int_distribution<int>(10, 80 + 40 * attempts)(rng);
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(delayMs);
    while (!exited && std::chrono::steady_clock::now() < until && !(exited = waitpid(pid, &status, WNOHANG) == pid))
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

// docs/robustness.md, second round: an unusable --out is one error line (it used to be an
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
    fs::permissions(d, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read |
                           fs::perms::others_exec);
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

}  // namespace
}  // namespace rtb::bench
