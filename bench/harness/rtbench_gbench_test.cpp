// rtbench as Google Benchmark's tools expect it: --benchmark_format on stdout, colour only where
// asked for or on a terminal, names that pair across engines and runs, microseconds, the engine's
// real thread count, one complete JSON per run (interrupted runs included); plus plan-time checks
// of the scenes a sweep names.
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "rtb/image.h"
#include "rtbench_gbench.h"
#include "rtbench_point.h"
#include "rtbench_test_util.h"
#include "rtbench_unit_test_util.h"

namespace rtb::bench {
namespace {

using nlohmann::json;

// The reporter in this process: a point of three repetitions comes with its aggregates, one of a
// single repetition alone, one that failed at once; each exactly once, in order.
TEST(RtbenchGbench, TheReporterHandsOverEachPointWithItsAggregates) {
  const fs::path dir = tempDir("reporter");
  benchmark::ClearRegisteredBenchmarks();
  FakeEngine engine;
  PointState three, one;
  registerPoint("three", 3, 0, [&](benchmark::State& s) { timeRenders(s, engine, true, three); });
  registerPoint("one", 1, 0, [&](benchmark::State& s) { timeRenders(s, engine, true, one); });
  registerPoint("failed", 2, 0, [&](benchmark::State& s) { s.SkipWithError("no device"); });
  std::vector<std::vector<GbRun>> points;
  GbenchFlags flags;
  flags.format = "json";
  RtbenchReporter reporter(flags, (dir / "out.json").string(),
                           [&](const std::vector<GbRun>& runs) { points.push_back(runs); });
  std::ostringstream out, err;
  reporter.SetOutputStream(&out);
  reporter.SetErrorStream(&err);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::ClearRegisteredBenchmarks();
  ASSERT_EQ(points.size(), 3u);
  std::vector<std::string> aggregates;
  for (const GbRun& r : points[0]) {
    EXPECT_EQ(r.run_name.function_name, "three");
    if (r.run_type == GbRun::RT_Aggregate) aggregates.push_back(r.aggregate_name);
  }
  EXPECT_EQ(points[0].size(), 3u + aggregates.size());
  for (const char* a : {"mean", "median", "stddev", "min", "max"})
    EXPECT_NE(std::find(aggregates.begin(), aggregates.end(), a), aggregates.end()) << a;
  ASSERT_EQ(points[1].size(), 1u);
  EXPECT_EQ(points[1][0].run_name.function_name, "one");
  ASSERT_FALSE(points[2].empty());
  EXPECT_TRUE(points[2][0].error_occurred);
  EXPECT_EQ(points[2][0].run_name.function_name, "failed");
  EXPECT_NO_THROW(json::parse(readFile(dir / "out.json")));
  fs::remove_all(dir);
}

struct Output {
  int code = -1;
  std::string out, err;
};

// rtbench with stdout and stderr apart; `prefix` goes before the command (environment, `script`).
Output rtbench(const std::vector<std::string>& args, const fs::path& dir, const std::string& prefix = "") {
  std::string cmd = std::string(RTBENCH_EXE);
  for (const std::string& a : args) cmd += " '" + a + "'";
  if (!prefix.empty()) cmd = prefix + " " + cmd;
  const int status = std::system((cmd + " >" + (dir / "stdout").string() + " 2>" + (dir / "stderr").string()).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, readFile(dir / "stdout"), readFile(dir / "stderr")};
}

// Under a pseudo-terminal (script(1)), where Google Benchmark's console would colour by default.
Output rtbenchOnATerminal(const std::vector<std::string>& args, const fs::path& dir, const std::string& env) {
  std::string inner = std::string(RTBENCH_EXE);
  for (const std::string& a : args) inner += " " + a;
  const std::string cmd = env + " script -qec \"" + inner + " 2>" + (dir / "stderr").string() + "\" /dev/null >" +
                          (dir / "stdout").string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, readFile(dir / "stdout"), readFile(dir / "stderr")};
}

std::vector<std::string> sweep(const fs::path& out) {
  auto a = tinySweep(out, "0,1");
  a.push_back("--no-reference");
  return a;
}

TEST(RtbenchGbench, FormatJsonIsTheOnlyThingOnStdout) {
  const fs::path d = tempDir("gbjson");
  const Output o = rtbench(
      [&] {
        auto a = sweep(d / "out");
        a.push_back("--benchmark_format=json");
        return a;
      }(),
      d);
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);  // throws (fails the test) unless stdout is one JSON document
  ASSERT_EQ(j["benchmarks"].size(), 2u) << o.out;
  for (const json& b : j["benchmarks"]) {
    EXPECT_TRUE(b["name"].get<std::string>().ends_with("/manual_time")) << b["name"];
    EXPECT_EQ(b["time_unit"], "us");
    EXPECT_EQ(b["threads_used"], 1.0);
  }
  // Debian's DEBUG-build notice is not repeated on every run (README explains it).
  EXPECT_EQ(o.err.find("Library was built as DEBUG"), std::string::npos) << o.err;
  fs::remove_all(d);
}

// Busy points measured once more when the sweep ends: the new rows replace the old, the console says
// so, and stdout stays one JSON document (the re-measured runs in it, as in rtbench's own JSON).
TEST(RtbenchGbench, BusyPointsAreMeasuredOnceMoreInTheSameJsonDocument) {
  const fs::path d = tempDir("gbbusy");
  auto args = sweep(d / "out");
  args.erase(std::find(args.begin(), args.end(), "--no-busy-remeasure"));
  args.insert(args.end(), {"--benchmark_format=json", "--busy-for-testing"});
  const Output o = rtbench(args, d);
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);
  EXPECT_EQ(j["benchmarks"].size(), 4u) << "two points, each measured twice";
  EXPECT_NE(o.err.find("rtbench: 2 point(s) measured while the machine was busy; 2 measured once more"),
            std::string::npos)
      << o.err;
  std::size_t again = 0;
  for (std::size_t at = o.err.find("rtbench: re-measured "); at != std::string::npos;
       at = o.err.find("rtbench: re-measured ", at + 1))
    ++again;
  EXPECT_EQ(again, 2u) << o.err;
  const ResultTable t = readTable(d / "out");
  ASSERT_EQ(t.rows().size(), 2u);
  for (const Row& r : t.rows()) {
    EXPECT_EQ(r.at("status"), "ok");
    EXPECT_FALSE(r.at("cpu_s").empty());
    EXPECT_FALSE(r.at("cpus").empty());
  }
  // rtbench's own JSON of the run holds both measurements of each point.
  const json m = json::parse(readFile(d / "out" / "manifest.json"));
  const json own = json::parse(readFile(d / "out" / m["runs"][0]["benchmark_json"].get<std::string>()));
  EXPECT_EQ(own["benchmarks"].size(), 4u);

  // With --benchmark_out, which Google Benchmark rewrites on each pass, nothing is measured again.
  auto withOut = sweep(d / "out2");
  withOut.erase(std::find(withOut.begin(), withOut.end(), "--no-busy-remeasure"));
  withOut.insert(withOut.end(), {"--busy-for-testing", "--benchmark_out=" + (d / "gb.json").string()});
  const Output o2 = rtbench(withOut, d);
  ASSERT_EQ(o2.code, 0) << o2.err;
  EXPECT_NE(o2.err.find("2 point(s) measured while the machine was busy (column busy); not measured again "
                        "(--benchmark_out would keep only the second pass)"),
            std::string::npos)
      << o2.err;
  EXPECT_EQ(json::parse(readFile(d / "gb.json"))["benchmarks"].size(), 2u);
  fs::remove_all(d);
}

TEST(RtbenchGbench, FormatCsvAndBadFormats) {
  const fs::path d = tempDir("gbcsv");
  const Output csv = rtbench(
      [&] {
        auto a = sweep(d / "out");
        a.push_back("--benchmark_format=csv");
        return a;
      }(),
      d);
  ASSERT_EQ(csv.code, 0) << csv.err;
  EXPECT_EQ(csv.out.rfind("name,iterations,real_time,cpu_time,time_unit", 0), 0u) << csv.out;
  const Output bad = rtbench(
      [&] {
        auto a = sweep(d / "out2");
        a.push_back("--benchmark_format=xml");
        return a;
      }(),
      d);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("--benchmark_format=xml: expected --benchmark_format=console, json or csv"), std::string::npos)
      << bad.err;
  fs::remove_all(d);
}

TEST(RtbenchGbench, ColourOnlyWhereAskedOrOnATerminal) {
  const fs::path d = tempDir("gbcolour");
  const std::string esc = "\x1b[";
  Output o = rtbench(sweep(d / "a"), d, "TERM=xterm");  // stdout is a file: no colour
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(o.out.find(esc), std::string::npos) << o.out;
  o = rtbench(
      [&] {
        auto a = sweep(d / "b");
        a.push_back("--benchmark_color=true");
        return a;
      }(),
      d);
  EXPECT_NE(o.out.find(esc), std::string::npos) << o.out;
  // On a terminal: colour by default, none with NO_COLOR, TERM=dumb or --benchmark_color=false.
  const std::string args =
      "--engines naive --sizes 16x12 --depths 0 --spp 1 --repetitions 1 --min-time 0 --no-reference --out ";
  o = rtbenchOnATerminal({args + (d / "c").string()}, d, "TERM=xterm");
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_NE(o.out.find(esc), std::string::npos) << o.out;
  o = rtbenchOnATerminal({args + (d / "e").string()}, d, "TERM=xterm NO_COLOR=1");
  EXPECT_EQ(o.out.find(esc), std::string::npos) << o.out;
  o = rtbenchOnATerminal({args + (d / "f").string()}, d, "TERM=dumb");
  EXPECT_EQ(o.out.find(esc), std::string::npos) << o.out;
  o = rtbenchOnATerminal({args + (d / "g").string() + " --benchmark_color=false"}, d, "TERM=xterm");
  EXPECT_EQ(o.out.find(esc), std::string::npos) << o.out;
  fs::remove_all(d);
}

// compare.py filters F naive embree replaces each filter's match in the names and pairs equal
// names: the two engines' names must differ only there. Embree's JSON says how many threads it used.
TEST(RtbenchGbench, EngineNamesPairAsCompareFiltersPairThem) {
  const fs::path d = tempDir("gbpair");
  auto a = sweep(d / "out");
  *(std::find(a.begin(), a.end(), "--engines") + 1) = "naive,embree";
  a.push_back("--benchmark_format=json");
  const Output o = rtbench(a, d);
  ASSERT_EQ(o.code, 0) << o.err;
  std::set<std::string> naive, embree;
  const json all = json::parse(o.out);
  for (const json& b : all["benchmarks"]) {
    const std::string name = b["name"];
    if (name.find("/naive/") != std::string::npos) naive.insert(std::regex_replace(name, std::regex("naive"), "[x]"));
    if (name.find("/embree/") != std::string::npos) {
      embree.insert(std::regex_replace(name, std::regex("embree"), "[x]"));
      EXPECT_GE(b["threads_used"].get<double>(), 1.0);
    }
  }
  if (embree.empty()) GTEST_SKIP() << "this rtbench has no Embree engine: ";
  EXPECT_EQ(naive, embree);
  EXPECT_EQ(naive.size(), 2u);
  fs::remove_all(d);
}

TEST(RtbenchGbench, BenchmarkOutIsWrittenAndNamedBesideOurs) {
  const fs::path d = tempDir("gbout2");
  auto a = sweep(d / "out");
  a.push_back("--benchmark_out=" + (d / "mine.json").string());
  const Output o = rtbench(a, d);
  ASSERT_EQ(o.code, 0) << o.err;
  const json run = json::parse(readFile(d / "out" / "manifest.json"))["runs"].back();
  EXPECT_EQ(run.value("benchmark_out", ""), (d / "mine.json").string());
  EXPECT_EQ(json::parse(readFile(d / "mine.json"))["benchmarks"].size(), 2u);
  EXPECT_EQ(json::parse(readFile(d / "out" / run.value("benchmark_json", "none")))["benchmarks"].size(), 2u);
  fs::remove_all(d);
}

// A run killed after its first point leaves valid JSON of that point; the resumed run writes its
// own file: together they cover every point.
TEST(RtbenchGbench, AnInterruptedRunKeepsItsJson) {
  const fs::path d = tempDir("gbresume");
  const fs::path out = d / "out";
  auto args = tinySweep(out, "0,1,2");
  args.push_back("--no-reference");
  auto slow = args;
  slow.insert(slow.end(), {"--pause-after-point-ms", "60000"});
  const pid_t pid = start(slow, d / "log1.txt");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (readTable(out).rows().size() < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ::kill(pid, SIGKILL);
  finish(pid);
  ASSERT_EQ(readTable(out).rows().size(), 1u) << readFile(d / "log1.txt");
  ASSERT_EQ(runRtbench(args, d / "log2.txt"), 0) << readFile(d / "log2.txt");
  std::vector<std::size_t> counts;
  std::set<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(out / "gbench")) {
    const json j = json::parse(readFile(e.path()));
    counts.push_back(j["benchmarks"].size());
    for (const json& b : j["benchmarks"]) names.insert(b["name"]);
  }
  std::sort(counts.begin(), counts.end());
  EXPECT_EQ(counts, (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(names.size(), 3u);
  const json runs = json::parse(readFile(out / "manifest.json"))["runs"];
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_NE(runs[0]["benchmark_json"], runs[1]["benchmark_json"]);
  fs::remove_all(d);
}

TEST(RtbenchPlan, AnUnknownSceneIsRefusedBeforeAnyPoint) {
  const fs::path d = tempDir("planscene");
  const Output o = rtbench({"--list", "--scenes", "pen-glas", "--out", (d / "out").string()}, d);
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.err.find("scene 'pen-glas': no built-in scene of that name"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("did you mean 'pen-glass'?"), std::string::npos) << o.err;
  fs::remove_all(d);
}

// Scene files in a sweep file are found beside the sweep file, wherever rtbench runs from.
TEST(RtbenchPlan, SweepFileScenesResolveBesideTheSweepFile) {
  const fs::path d = tempDir("plansweep");
  fs::create_directories(d / "study" / "scenes");
  std::ofstream(d / "study" / "scenes" / "quad.geo")
      << "1 4 0 1 2 3  0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 1 1 0 1";
  std::ofstream(d / "study" / "scenes" / "quad.json")
      << R"({"camera": {"eye": [0.5, 0.5, 2], "target": [0.5, 0.5, 0]}, "materials": {"m": {}}, )"
         R"("meshes": [{"file": "quad.geo", "material": "m"}]})";
  std::ofstream(d / "study" / "sweep.json")
      << R"({"scenes": ["scenes/quad.json"], "engines": ["naive"], "sizes": ["8x6"],
    "depths": [0], "spp": [1], "reference": false})";
  const Output o =
      rtbench({"--sweep", (d / "study" / "sweep.json").string(), "--list", "--out", (d / "out").string()}, d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("todo    " + (d / "study" / "scenes" / "quad.json").string() + "/naive/8x6"), std::string::npos)
      << o.out;
  fs::remove_all(d);
}

// The sweep's images say which point they are (the row has the timings).
TEST(RtbenchImages, CarryTheirPoint) {
  if (!imageFormatKeepsAttributes("x.exr")) GTEST_SKIP() << "no OpenImageIO in this build";
  const fs::path d = tempDir("images");
  auto a = tinySweep(d / "out", "1");
  a.push_back("--no-reference");
  ASSERT_EQ(runRtbench(a, d / "log.txt"), 0) << readFile(d / "log.txt");
  const Row row = readTable(d / "out").rows().at(0);
  std::map<std::string, std::string> attr;
  for (const ImageAttribute& x : readImageAttributes((d / "out" / row.at("image")).string())) attr[x.name] = x.text();
  EXPECT_EQ(attr["rtb:program"], "rtbench");
  EXPECT_EQ(attr["rtb:point"], row.at("key"));
  EXPECT_EQ(attr["rtb:engine"], "naive");
  EXPECT_EQ(attr["rtb:max_depth"], "1");
  EXPECT_EQ(attr["rtb:commit"], row.at("commit"));
  EXPECT_EQ(attr.count("rtb:render_seconds"), 0u);
  fs::remove_all(d);
}

}  // namespace
}  // namespace rtb::bench
