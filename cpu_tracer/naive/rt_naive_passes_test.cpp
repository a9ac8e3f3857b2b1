// rt-naive renders in sample passes (cpu_tracer/sample_passes.h): live progress by pass under a
// pseudo-terminal, a partial image and stats on SIGINT, an immediate exit on a second one, and a
// finished render that is the very image of the single-loop renderer.
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "naive/naive_engine.h"
#include "rtb/image.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

// rt-naive on a pseudo-terminal (stdout and stderr), read as it writes. Not a timing test: the
// deadline only keeps a broken build from hanging the suite.
class PtyRun {
 public:
  explicit PtyRun(const std::string& args) {
    m_pid = ::forkpty(&m_fd, nullptr, nullptr, nullptr);
    if (m_pid == 0) {
      ::execl("/bin/sh", "sh", "-c", (std::string("exec ") + RTB_NAIVE_BIN + " " + args).c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~PtyRun() {
    if (m_pid > 0 && m_status < 0) ::kill(m_pid, SIGKILL), wait();
    if (m_fd >= 0) ::close(m_fd);
  }
  // Reads until `done(output)` holds or the process ends; false if it ended first.
  bool readUntil(const std::function<bool(const std::string&)>& done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (!done(output)) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      pollfd p{m_fd, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::read(m_fd, buf, sizeof buf);
      if (n <= 0) return false;  // EIO: the child closed the terminal
      output.append(buf, std::size_t(n));
    }
    return true;
  }
  int wait() {
    readUntil([](const std::string&) { return false; });
    int status = 0;
    ::waitpid(m_pid, &status, 0);
    m_status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return m_status;
  }
  void signal(int sig) const { ::kill(m_pid, sig); }
  // Whether the process has a handler for `sig` installed (SigCgt in /proc/PID/status).
  // Whether rt-naive (not the /bin/sh that execs it: dash catches SIGINT for a moment) handles sig.
  bool catches(int sig) const {
    std::ifstream comm("/proc/" + std::to_string(m_pid) + "/comm");
    std::string name;
    if (!std::getline(comm, name) || name != "rt-naive") return false;
    std::ifstream status("/proc/" + std::to_string(m_pid) + "/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("SigCgt:", 0) == 0) return (std::stoull(line.substr(7), nullptr, 16) >> (sig - 1)) & 1;
    return false;
  }
  std::string output;

 private:
  pid_t m_pid = -1;
  int m_fd = -1;
  int m_status = -1;
};

// The highest "N/M spp" a progress line has shown.
std::uint32_t sppShown(const std::string& out) {
  static const std::regex re(R"((\d+)/(\d+) spp)");
  std::uint32_t best = 0;
  for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator(); ++it)
    best = std::max<std::uint32_t>(best, std::uint32_t(std::stoul((*it)[1])));
  return best;
}

fs::path tempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path p = fs::temp_directory_path() /
                     (std::string("rt_naive_passes_") + info->name() + "_" + std::to_string(::getpid()) + "_" + name);
  fs::remove(p);
  return p;
}

TEST(RtNaivePasses, ProgressMovesBySamplePassOnATerminal) {
  // 32x24 at 100000 spp: the issue's render that printed nothing for 8 s. The first pass reports
  // at once; then it is stopped (SIGINT) rather than waited for.
  PtyRun run("--scene pen-glass --width 32 --height 24 --spp 100000 --depth 3 --no-estimate");
  // Rewritten in place: \r-updates carrying the samples, the rate and the time left.
  const std::regex line(
      R"(\rrt-naive: \d+/100000 spp \(\d+\.\d%\), \d+\.\d\d [Mk]rays/s, \d+\.\d s elapsed, about [^\r\n]+ left)");
  auto updates = [&](const std::string& o) {
    return std::distance(std::sregex_iterator(o.begin(), o.end(), line), std::sregex_iterator());
  };
  // Two passes done, and two updates with a rate (however slow the machine makes each pass).
  ASSERT_TRUE(run.readUntil([&](const std::string& o) { return updates(o) >= 2 && sppShown(o) >= 2; })) << run.output;
  EXPECT_EQ(run.output.find('\n'), std::string::npos) << "a terminal gets one line, rewritten:\n" << run.output;
  run.signal(SIGINT);
  EXPECT_EQ(run.wait(), 130) << run.output;
}

// Ctrl-C while the estimate's pilots run stops there: the render's first pass (a minute here) is
// not started, nothing is written. The signal is sent once the handler is in place, while the one
// pilot (mirror-box at depth 300: a 128x93 render of 600 rays a pixel) runs.
TEST(RtNaivePasses, SigintDuringTheEstimateStartsNoRender) {
  const fs::path out = tempPath("never.pfm");
  PtyRun run("--scene mirror-box --width 512 --height 374 --spp 4 --depth 300 --out " + out.string());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!run.catches(SIGINT) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(run.catches(SIGINT));
  run.signal(SIGINT);
  EXPECT_EQ(run.wait(), 130) << run.output;
  EXPECT_NE(run.output.find("SIGINT during the estimate: nothing rendered, nothing written"), std::string::npos)
      << run.output;
  EXPECT_EQ(run.output.find("spp ("), std::string::npos) << "a render pass started:\n" << run.output;
  EXPECT_FALSE(fs::exists(out));
}

TEST(RtNaivePasses, SigintWritesThePartialImageAndStats) {
  const fs::path out = tempPath("partial.pfm"), stats = tempPath("partial.json");
  PtyRun run("--scene pen-glass --width 32 --height 24 --spp 100000 --depth 3 --no-estimate --out " + out.string() +
             " --stats " + stats.string());
  ASSERT_TRUE(run.readUntil([](const std::string& o) { return sppShown(o) >= 2; })) << run.output;
  run.signal(SIGINT);
  ASSERT_EQ(run.wait(), 130) << run.output;
  EXPECT_NE(run.output.find("interrupted: finishing the sample pass in flight"), std::string::npos) << run.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(run.output, m,
                                std::regex(R"(SIGINT: stopped at (\d+) of 100000 spp \(a partial render\); wrote )")))
      << run.output;
  const std::uint32_t reached = std::uint32_t(std::stoul(m[1]));
  EXPECT_GE(reached, 2u);
  EXPECT_LT(reached, 100000u);

  const nlohmann::json j = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_EQ(j.at("partial"), true);
  EXPECT_EQ(j.at("spp_reached"), reached);
  EXPECT_EQ(j.at("settings").at("spp"), 100000);
  // The partial image is the mean of samples 0..reached-1: a finished render at that spp, exactly
  // (the sample offsets depend on pixel, sample index and seed only, for spp above 1).
  const Image partial = readImage(out.string());
  const FlatScene scene = flatten(loadScene("pen-glass"));
  auto engine = makeNaiveEngine(EngineOptions{});
  engine->build(scene);
  RenderSettings s = loadScene("pen-glass").settings;
  s.width = 32, s.height = 24, s.spp = reached, s.maxDepth = 3;
  const RenderResult full = engine->render(s, {});
  EXPECT_EQ(full.samplesDone, reached);
  ASSERT_EQ(partial.rgb.size(), full.image.rgb.size());
  EXPECT_TRUE(partial.rgb == full.image.rgb);
  EXPECT_EQ(j.at("rays").at("total"), full.rays.total());
  fs::remove(out), fs::remove(stats);
}

TEST(RtNaivePasses, SecondSigintQuitsAtOnceWritingNothing) {
  // One pass of this render takes seconds with the naive engine: both signals land inside it.
  const fs::path out = tempPath("never.pfm");
  PtyRun run("--scene pen-glass --width 160 --height 117 --spp 4 --depth 10 --no-estimate --out " + out.string());
  ASSERT_TRUE(run.readUntil([](const std::string& o) { return o.find("0/4 spp") != std::string::npos; })) << run.output;
  run.signal(SIGINT);
  ASSERT_TRUE(run.readUntil([](const std::string& o) { return o.find("interrupted:") != std::string::npos; }))
      << run.output;
  run.signal(SIGINT);
  EXPECT_EQ(run.wait(), 130) << run.output;
  EXPECT_NE(run.output.find("interrupted again: quitting, nothing written"), std::string::npos) << run.output;
  EXPECT_FALSE(fs::exists(out));
}

TEST(RtNaivePasses, SigtermIsAnInterruptToo) {
  const fs::path stats = tempPath("term.json");
  PtyRun run("--scene pen-glass --width 32 --height 24 --spp 100000 --depth 3 --no-estimate --stats " + stats.string());
  ASSERT_TRUE(run.readUntil([](const std::string& o) { return sppShown(o) >= 1; })) << run.output;
  run.signal(SIGTERM);
  EXPECT_EQ(run.wait(), 143) << run.output;
  EXPECT_NE(run.output.find("SIGTERM: stopped at"), std::string::npos) << run.output;
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(stats)).at("partial"), true);
  fs::remove(stats);
}

// Passes change the schedule, never the sums: a render stopped and reported on pass by pass is the
// image of a render without progress reports, bit for bit, with the same rays.
TEST(RtNaivePasses, PassesAddTheSameSamplesAsOneLoop) {
  const Scene scene = loadScene("pen-glass");
  const FlatScene flat = flatten(scene);
  RenderSettings s = scene.settings;
  s.width = 24, s.height = 18, s.spp = 37, s.maxDepth = 6;
  for (bool dbl : {false, true}) {
    SCOPED_TRACE(dbl ? "double" : "float");
    EngineOptions o;
    o.doublePrecision = dbl;
    auto engine = makeNaiveEngine(o);
    engine->build(flat);
    std::uint32_t reports = 0, lastDone = 0;
    bool monotonic = true;
    const RenderResult r = engine->render(s, [&](const RenderProgress& p) {
      ++reports;
      monotonic = monotonic && p.samplesDone >= lastDone;
      lastDone = p.samplesDone;
      return true;
    });
    EXPECT_EQ(r.samplesDone, 37u);
    EXPECT_TRUE(monotonic);
    EXPECT_GE(reports, 18u);  // at least every row of the first pass
    const RenderResult single = engine->render(s, {});
    EXPECT_TRUE(r.image.rgb == single.image.rgb);
    EXPECT_EQ(r.rays, single.rays);
  }
}

// A progress callback that says stop ends the render after its pass in flight: every pixel then
// holds the same number of samples.
TEST(RtNaivePasses, StopKeepsWholePasses) {
  const Scene scene = loadScene("pen-glass");
  const FlatScene flat = flatten(scene);
  RenderSettings s = scene.settings;
  s.width = 16, s.height = 12, s.spp = 50, s.maxDepth = 4;
  auto engine = makeNaiveEngine(EngineOptions{});
  engine->build(flat);
  const RenderResult r = engine->render(s, [](const RenderProgress&) { return false; });
  EXPECT_EQ(r.samplesDone, 1u);  // the first pass is one sample
  // Stopped after two samples or more: the image of a finished render at that spp.
  const RenderResult r2 = engine->render(s, [](const RenderProgress& p) { return p.samplesDone < 2; });
  ASSERT_GE(r2.samplesDone, 2u);
  ASSERT_LT(r2.samplesDone, 50u);
  RenderSettings reached = s;
  reached.spp = r2.samplesDone;
  const RenderResult full = engine->render(reached, {});
  EXPECT_TRUE(r2.image.rgb == full.image.rgb);
  EXPECT_EQ(r2.rays, full.rays);
}

}  // namespace
}  // namespace rtb
