// Helpers of the rtbench end-to-end tests (rtbench as a subprocess on tiny sweeps), shared by
// the test files of the harness's pieces.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rtbench_table.h"

extern char** environ;

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;

inline fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("rtbench_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Starts rtbench with `args`, its output going to `log`, with `extraEnv` ("NAME=value") added to
// this process's environment. Returns the child's pid.
inline pid_t start(const std::vector<std::string>& args, const fs::path& log,
                   const std::vector<std::string>& extraEnv = {}) {
  std::vector<std::string> all = {RTBENCH_EXE};
  all.insert(all.end(), args.begin(), args.end());
  // A sweep's busy points are measured again only where a test asks (--busy-for-testing): otherwise
  // what a test sees would depend on the machine's load.
  const bool sweep = !args.empty() && args[0].rfind("--", 0) == 0;
  const auto has = [&args](const char* flag) { return std::find(args.begin(), args.end(), flag) != args.end(); };
  if (sweep && !has("--busy-for-testing") && !has("--no-busy-remeasure")) all.push_back("--no-busy-remeasure");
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

inline int finish(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

inline int runRtbench(const std::vector<std::string>& args, const fs::path& log,
                      const std::vector<std::string>& env = {}) {
  return finish(start(args, log, env));
}

inline std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline ResultTable readTable(const fs::path& out) {
  ResultTable t;
  t.load((out / "rtbench.csv").string());
  return t;
}

// The last non-empty line of a log (the one-line error of a refused run).
inline std::string lastLine(const fs::path& log) {
  std::istringstream in(readFile(log));
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

// The points of a tiny sweep: naive, 16x12, 1 spp, the given depths.
inline std::vector<std::string> tinySweep(const fs::path& out, const std::string& depths) {
  // clang-format off
  return {"--engines", "naive", "--sizes", "16x12", "--depths", depths, "--spp", "1", "--repetitions", "1",
          "--min-time", "0", "--max-seconds-per-point", "60", "--out", out.string(), "--machine", "test-machine",
          "--no-busy-remeasure"};
  // clang-format on
}

}  // namespace
}  // namespace rtb::bench
