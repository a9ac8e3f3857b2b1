#include "rtbench_gbench.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "rtb/error.h"
#include "rtb/files.h"

namespace rtb::bench {
namespace {

std::optional<bool> parseBool(std::string v, const std::string& flag) {
  std::transform(v.begin(), v.end(), v.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (v == "true" || v == "yes" || v == "1" || v == "on" || v == "force") return true;
  if (v == "false" || v == "no" || v == "0" || v == "off") return false;
  if (v == "auto") return std::nullopt;
  throw Error(flag + "=" + v + ": expected true, false or auto");
}

// Debian's libbenchmark is built without NDEBUG, so every console context starts with this line;
// it concerns the library's own bookkeeping, not the renders rtbench times (README says so).
constexpr const char* kDebugWarning = "Library was built as DEBUG";

}  // namespace

GbenchFlags parseGbenchFlags(const std::vector<std::string>& flags) {
  GbenchFlags g;
  for (const std::string& f : flags) {
    const std::size_t eq = f.find('=');
    const std::string name = f.substr(0, eq), value = eq == std::string::npos ? "" : f.substr(eq + 1);
    if (name == "--benchmark_format") {
      if (value != "console" && value != "json" && value != "csv")
        throw Error(f + ": expected --benchmark_format=console, json or csv");
      g.format = value;
    } else if (name == "--benchmark_color") {
      g.colour = eq == std::string::npos ? std::optional<bool>(true) : parseBool(value, name);
    } else if (name == "--benchmark_counters_tabular") {
      g.tabular = eq == std::string::npos || parseBool(value, name).value_or(false);
    } else if (name == "--benchmark_out") {
      if (value.empty()) throw Error(f + ": expected --benchmark_out=FILE (one argument, with '=')");
      g.out = value;
    }
  }
  return g;
}

bool consoleColour(const GbenchFlags& flags) {
  if (flags.colour) return *flags.colour;
  const char* noColour = std::getenv("NO_COLOR");
  if (noColour && *noColour) return false;
  const char* term = std::getenv("TERM");
  return ::isatty(1) && term && *term && std::string(term) != "dumb";
}

bool initializeGbench(const std::vector<std::string>& flags,
                      const std::vector<std::pair<std::string, std::string>>& context) {
  // Google Benchmark keeps argv[0] (the JSON's "executable") for the process's life.
  static std::vector<std::string> args;
  args = {"rtbench"};
  for (const std::string& f : flags) args.push_back(f);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  int argc = int(argv.size());
  argv.push_back(nullptr);
  benchmark::Initialize(&argc, argv.data());
  if (benchmark::ReportUnrecognizedArguments(argc, argv.data())) return false;
  for (const auto& [name, value] : context) benchmark::AddCustomContext(name, value);
  return true;
}

std::string gbenchFilter() {
  const std::string f = benchmark::GetBenchmarkFilter();
  return f.empty() || f == "all" || f == "." ? ".*" : f;
}

void registerPoint(const std::string& name, int repetitions, double minTime,
                   std::function<void(benchmark::State&)> body) {
  auto* b = benchmark::RegisterBenchmark(name.c_str(), std::move(body));
  // Microseconds: compare.py prints whole numbers of the unit, and renders of a few ms are common.
  b->Unit(benchmark::kMicrosecond)->Repetitions(repetitions)->UseManualTime();
  b->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
  b->ComputeStatistics("max", [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); });
  if (minTime > 0)
    b->MinTime(minTime);
  else
    b->Iterations(1);
}

std::string gbenchJsonName(std::string started, std::size_t runIndex) {
  started.erase(std::remove(started.begin(), started.end(), ':'), started.end());
  return "benchmark-" + started + "-run" + std::to_string(runIndex) + ".json";
}

double runMilliseconds(const benchmark::BenchmarkReporter::Run& run) {
  return run.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(run.time_unit) * 1e3;
}

RtbenchReporter::RtbenchReporter(const GbenchFlags& flags, std::string jsonPath, PointDone pointDone)
    : m_jsonPath(std::move(jsonPath)), m_pointDone(std::move(pointDone)) {
  if (flags.format == "json") {
    m_display = std::make_unique<benchmark::JSONReporter>();
  } else if (flags.format == "csv") {
    m_display = std::make_unique<benchmark::CSVReporter>();
  } else {
    int o = benchmark::ConsoleReporter::OO_None;
    if (consoleColour(flags)) o |= benchmark::ConsoleReporter::OO_Color;
    if (flags.tabular) o |= benchmark::ConsoleReporter::OO_Tabular;
    m_display = std::make_unique<benchmark::ConsoleReporter>(benchmark::ConsoleReporter::OutputOptions(o));
  }
}

bool RtbenchReporter::ReportContext(const Context& context) {
  if (m_shown) return true;  // a later call of the same run: its context is shown and kept
  m_shown = true;
  m_context.emplace(context);
  std::ostringstream err;
  m_display->SetOutputStream(&GetOutputStream());
  m_display->SetErrorStream(&err);
  const bool ok = m_display->ReportContext(context);
  std::istringstream lines(err.str());
  for (std::string line; std::getline(lines, line);)
    if (line.find(kDebugWarning) == std::string::npos) GetErrorStream() << line << "\n";
  m_display->SetErrorStream(&GetErrorStream());
  rewriteJson();
  return ok;
}

void RtbenchReporter::ReportRuns(const std::vector<Run>& runs) {
  // A point skipped by the budget is no error: one line saying so, not the console's "ERROR OCCURRED".
  const bool skipped = !runs.empty() && std::all_of(runs.begin(), runs.end(), [](const Run& r) {
    return r.error_occurred && r.error_message.rfind("skipped: ", 0) == 0;
  });
  if (skipped)
    GetOutputStream() << runs.front().benchmark_name() << "  skipped (" << runs.front().error_message.substr(9)
                      << ")\n";
  else
    m_display->ReportRuns(runs);
  m_runs.insert(m_runs.end(), runs.begin(), runs.end());
  rewriteJson();
  if (runs.empty()) return;
  if (!m_point.empty() &&
      (runs.front().run_name.str() != m_point.front().run_name.str() || runs.front().run_type == Run::RT_Iteration))
    handOver();  // aggregates that never came
  const std::size_t ok = std::count_if(
      runs.begin(), runs.end(), [](const Run& r) { return r.run_type == Run::RT_Iteration && !r.error_occurred; });
  const bool errors = std::any_of(runs.begin(), runs.end(), [](const Run& r) { return r.error_occurred; });
  m_point.insert(m_point.end(), runs.begin(), runs.end());
  // Aggregates follow successful repetitions only from two on.
  if (errors || ok < 2 || runs.front().run_type == Run::RT_Aggregate) handOver();
}

void RtbenchReporter::handOver() {
  std::vector<Run> point;
  point.swap(m_point);
  if (std::any_of(point.begin(), point.end(), [](const Run& r) { return r.run_type == Run::RT_Iteration; }))
    m_pointDone(point);
}

void RtbenchReporter::Finalize() {
  if (!m_point.empty()) handOver();
  if (m_hold)
    m_finalizePending = true;
  else
    m_display->Finalize();
  rewriteJson();
}

void RtbenchReporter::finish() {
  if (m_finalizePending) m_display->Finalize();
  m_finalizePending = false;
}

// The whole document again, replaced atomically: valid JSON whenever the run stops.
void RtbenchReporter::rewriteJson() {
  if (!m_context) return;
  std::ostringstream out, err;
  benchmark::JSONReporter json;
  json.SetOutputStream(&out);
  json.SetErrorStream(&err);
  json.ReportContext(*m_context);
  if (!m_runs.empty()) json.ReportRuns(m_runs);
  json.Finalize();
  writeFileAtomic(m_jsonPath, out.str());
}

}  // namespace rtb::bench
