// rt-vulkan's hostile-environment rows (docs/robustness.md): no Vulkan loader, no driver, a
// device index that does not exist, and a device lost mid-render (injected with RTB_VK_FAULT). Each
// must be one line on stderr, exit code 1 and no output file.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

struct ProcessResult {
  int code = -1;
  std::string output;
};

// Runs rt-vulkan through the shell with `env` prefixed, stderr folded into the output.
ProcessResult rtVulkan(const std::string& env, const std::string& args) {
  const std::string cmd = env + " " + RT_VULKAN_EXE + " " + args + " 2>&1";
  ProcessResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), int(buf.size()), p)) r.output += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n + (!s.empty() && s.back() != '\n');
}

fs::path outFile(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("rt_vulkan_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove(p);
  return p;
}

// The contract of every row: exit code 1, one line on stderr containing `needle`, no output file.
::testing::AssertionResult failsInOneLine(const ProcessResult& r, const std::string& needle, const fs::path& out) {
  if (r.code != 1) return ::testing::AssertionFailure() << "exit code " << r.code << ", expected 1:\n" << r.output;
  if (lines(r.output) != 1)
    return ::testing::AssertionFailure() << lines(r.output) << " lines, expected 1:\n" << r.output;
  if (r.output.find(needle) == std::string::npos)
    return ::testing::AssertionFailure() << "no '" << needle << "' in:\n" << r.output;
  if (fs::exists(out)) return ::testing::AssertionFailure() << out << " was written";
  return ::testing::AssertionSuccess();
}

bool deviceAvailable(std::string& why) {
  const ProcessResult r = rtVulkan("", "--list-devices");
  why = r.output;
  return r.code == 0 && r.output.find(": runs --mode ") != std::string::npos;
}

// Each device names its UUID (32 hex digits), which tells the GPUs of one node apart.
TEST(RtVulkan, ListDevicesNamesEachDevicesUuid) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const ProcessResult r = rtVulkan("", "--list-devices");
  std::istringstream in(r.output);
  int devices = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.find(": runs --mode ") == std::string::npos && line.find(": cannot trace") == std::string::npos) continue;
    ++devices;
    const auto at = line.find("; UUID ");
    ASSERT_NE(at, std::string::npos) << line;
    const std::string uuid = line.substr(at + 7, 32);
    EXPECT_EQ(uuid.find_first_not_of("0123456789abcdef"), std::string::npos) << line;
    EXPECT_EQ(uuid.size(), 32u) << line;
  }
  EXPECT_GE(devices, 1) << r.output;
}

TEST(RtVulkan, NoLoaderIsOneLine) {
  const fs::path out = outFile("noloader.pfm");
  const ProcessResult r =
      rtVulkan("RTB_VULKAN_LOADER=/nonexistent/libvulkan.so.1", "--width 8 --height 6 -q --out " + out.string());
  EXPECT_TRUE(failsInOneLine(r, "no Vulkan loader", out));
}

TEST(RtVulkan, NoDriverIsOneLine) {
  const fs::path out = outFile("nodriver.pfm");
  const ProcessResult r =
      rtVulkan("VK_DRIVER_FILES=/nonexistent.json VK_ICD_FILENAMES=/nonexistent.json RTB_VALIDATION=0",
               "--width 8 --height 6 -q --out " + out.string());
  EXPECT_TRUE(failsInOneLine(r, "no Vulkan driver", out));
}

TEST(RtVulkan, MissingDeviceIndexIsOneLine) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const fs::path out = outFile("nodevice.pfm");
  const ProcessResult r = rtVulkan("RTB_VALIDATION=0", "--device 99 --width 8 --height 6 -q --out " + out.string());
  EXPECT_TRUE(failsInOneLine(r, "--device 99: there are only", out));
}

TEST(RtVulkan, DeviceLostMidRenderIsOneLineAndNoFile) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  // The first submits upload the scene and build the acceleration structures; a long render's
  // later ones trace. Losing the device at any of them must end the same way.
  for (int submit : {1, 4, 12}) {
    SCOPED_TRACE("device lost at submit " + std::to_string(submit));
    const fs::path out = outFile("lost" + std::to_string(submit) + ".pfm");
    const ProcessResult r = rtVulkan("RTB_VK_FAULT=device-lost:" + std::to_string(submit),
                                     "--width 160 --height 117 --spp 16 --depth 3 -q --out " + out.string());
    EXPECT_TRUE(failsInOneLine(r, "device lost in vkWaitForFences (VK_ERROR_DEVICE_LOST)", out));
  }
  // And without the fault the same command renders.
  const fs::path out = outFile("ok.pfm");
  const ProcessResult r = rtVulkan("", "--width 160 --height 117 --spp 16 --depth 3 -q --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out));
  fs::remove(out);
}

// A driver manifest for failing_icd.cpp: a driver whose device list fails with
// VK_ERROR_INITIALIZATION_FAILED, as a GPU driver's does on a machine without its GPU.
fs::path failingDriver() {
  const fs::path p = outFile("failing_icd.json");
  std::ofstream(p) << R"({"file_format_version": "1.0.0", "ICD": {"library_path": ")" << RTB_FAILING_ICD
                   << R"(", "api_version": "1.3.0"}})";
  return p;
}

// The manifests of the drivers installed here (the loader's standard folder), with `first` in front.
std::string driversWith(const fs::path& first) {
  std::string list = first.string();
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/usr/share/vulkan/icd.d", ec))
    if (e.path().extension() == ".json") list += ":" + e.path().string();
  return list;
}

TEST(RtVulkan, ListDevicesSkipsAndNamesADriverThatCannotStart) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const fs::path bad = failingDriver();
  const std::string env = "unset VK_DRIVER_FILES; RTB_VALIDATION=0 VK_ICD_FILENAMES=" + driversWith(bad);
  const ProcessResult r = rtVulkan(env, "--list-devices");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("rt-vulkan: skipped Vulkan driver " + bad.string() +
                          ": Vulkan: vkEnumeratePhysicalDevices failed: VK_ERROR_INITIALIZATION_FAILED"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find(": runs --mode "), std::string::npos) << r.output;  // the working devices are listed
  // A render picks a working device, saying which driver it left out.
  const fs::path out = outFile("skipped.pfm");
  const ProcessResult render = rtVulkan(env, "--width 8 --height 6 --spp 1 -q --out " + out.string());
  EXPECT_EQ(render.code, 0) << render.output;
  EXPECT_NE(render.output.find("vulkan: skipped a driver that cannot start: " + bad.string()), std::string::npos)
      << render.output;
  EXPECT_TRUE(fs::exists(out));
  fs::remove(out), fs::remove(bad);
}

// The loader answers a driver list holding a manifest that is not JSON with "out of host memory" for
// the whole list; the manifest is named and left out, and the working drivers render.
TEST(RtVulkan, AGarbageDriverManifestIsSkippedAndTheWorkingDriverRenders) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const fs::path garbage = outFile("garbage_icd.json");
  std::ofstream(garbage) << "this is not a driver manifest {";
  const std::string env = "unset VK_ICD_FILENAMES; RTB_VALIDATION=0 VK_DRIVER_FILES=" + driversWith(garbage);
  const fs::path out = outFile("garbage.pfm");
  const ProcessResult r = rtVulkan(env, "--width 8 --height 6 --spp 1 -q --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped a driver that cannot start: " + garbage.string() +
                          ": not a driver manifest (not valid JSON)"),
            std::string::npos)
      << r.output;
  EXPECT_TRUE(fs::exists(out));
  fs::remove(out), fs::remove(garbage);
}

// Without ray counters the summary says so, rather than "0 rays (0.00 Mrays/s)".
TEST(RtVulkan, NoCountRaysSaysRaysWereNotCounted) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const ProcessResult r = rtVulkan("RTB_VALIDATION=0", "--width 8 --height 6 --spp 1 --no-estimate --no-count-rays");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("rays not counted (--no-count-rays)"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find(" 0 rays"), std::string::npos) << r.output;
}

// A fault-injection value that means nothing is refused, not ignored (or read as a prefix).
TEST(RtVulkan, MalformedFaultInjectionIsRefused) {
  const fs::path out = outFile("fault.pfm");
  for (const std::string fault : {"bogus", "device-lost:1x", "device-lost:0", "device-lost:"}) {
    SCOPED_TRACE(fault);
    const ProcessResult r =
        rtVulkan("RTB_VALIDATION=0 RTB_VK_FAULT=" + fault, "--width 8 --height 6 -q --out " + out.string());
    EXPECT_TRUE(failsInOneLine(r, "RTB_VK_FAULT=" + fault + ": expected device-lost:N (N >= 1", out));
  }
}

TEST(RtVulkan, OnlyDriversThatCannotStartIsOneLineNamingThem) {
  const fs::path bad = failingDriver();
  const fs::path out = outFile("nodrivers.pfm");
  const std::string env = "unset VK_DRIVER_FILES; RTB_VALIDATION=0 VK_ICD_FILENAMES=" + bad.string();
  for (const std::string& args : {std::string("--list-devices"), "--width 8 --height 6 -q --out " + out.string()}) {
    SCOPED_TRACE(args);
    const ProcessResult r = rtVulkan(env, args);
    EXPECT_TRUE(failsInOneLine(r,
                               "no Vulkan driver could start: " + bad.string() +
                                   ": Vulkan: vkEnumeratePhysicalDevices failed: VK_ERROR_INITIALIZATION_FAILED",
                               out));
  }
  fs::remove(bad);
}

// What --list-devices says is what the engine does: on a device whose compute shaders lack
// subgroup arithmetic (injected), it lists pipeline only, and --mode query is refused naming that.
TEST(RtVulkan, ListDevicesSaysWhichModesTheEngineWillRun) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const std::string fault = "RTB_VALIDATION=0 RTB_VK_FAULT=no-subgroup-arithmetic";
  const ProcessResult list = rtVulkan(fault, "--list-devices");
  ASSERT_EQ(list.code, 0) << list.output;
  EXPECT_NE(list.output.find(
                "runs --mode pipeline only (auto: pipeline); not query: no subgroup arithmetic in compute shaders"),
            std::string::npos)
      << list.output;
  const fs::path out = outFile("query.pfm");
  const ProcessResult query = rtVulkan(fault, "--mode query --width 8 --height 6 -q --out " + out.string());
  EXPECT_TRUE(failsInOneLine(query, "--mode query: Vulkan device", out));
  EXPECT_NE(query.output.find("cannot run the ray-query path: no subgroup arithmetic in compute shaders"),
            std::string::npos)
      << query.output;
  EXPECT_EQ(query.output.find("VK_KHR_ray_query"), std::string::npos) << query.output;
  // auto takes what the listing promised.
  const fs::path stats = outFile("auto.json");
  const ProcessResult autoMode = rtVulkan(fault, "--width 8 --height 6 -q --stats " + stats.string());
  ASSERT_EQ(autoMode.code, 0) << autoMode.output;
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(stats)).at("engine"), "vulkan:pipeline");
  fs::remove(stats);
  // Without the fault, lavapipe runs both.
  const ProcessResult plain = rtVulkan("RTB_VALIDATION=0", "--list-devices");
  EXPECT_NE(plain.output.find("runs --mode query and --mode pipeline (auto: query)"), std::string::npos)
      << plain.output;
}

// Progress by submit: rt-vulkan stopped by SIGINT after its first frames keeps them (partial stats).
TEST(RtVulkan, SigintKeepsTheFramesDone) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const fs::path stats = outFile("partial.json");
  // Signalled once its progress log shows the render under way (the log's first line comes after
  // 5 s); unstopped, the render would take hours.
  const std::string cmd = std::string("RTB_VALIDATION=0 ") + RT_VULKAN_EXE +
                          " --width 32 --height 24 --spp 1000000 --depth 3 --no-estimate --stats " + stats.string() +
                          " 2>&1 & echo pid=$!; wait $!; echo exit=$?";
  ProcessResult r;
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::array<char, 4096> buf;
  pid_t pid = -1;
  while (fgets(buf.data(), int(buf.size()), p)) {
    const std::string line = buf.data();
    r.output += line;
    if (line.rfind("pid=", 0) == 0) pid = std::stoi(line.substr(4));
    if (pid > 0 && line.find("/1000000 spp (") != std::string::npos) ::kill(pid, SIGINT), pid = -1;
  }
  pclose(p);
  EXPECT_NE(r.output.find("exit=130"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rt-vulkan: SIGINT: stopped at "), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_EQ(j.at("partial"), true);
  EXPECT_GE(j.at("spp_reached").get<int>(), 1);
  EXPECT_LT(j.at("spp_reached").get<int>(), 1000000);
  EXPECT_GT(j.at("rays").at("total").get<double>(), 0);
  fs::remove(stats);
}

// The cold-start breakdown of --stats (scripts/cold_start.py stacks it): every phase of the process
// is there, none negative, together no longer than the process's wall time as the parent saw it,
// and the engine's own phases lie inside the CLI phase that runs them.
TEST(RtVulkan, StatsBreakDownTheColdStart) {
  std::string why;
  if (!deviceAvailable(why)) GTEST_SKIP() << "no Vulkan device with ray tracing: " << why;
  const fs::path stats = outFile("phases.json");
  const auto t0 = std::chrono::steady_clock::now();
  const ProcessResult r = rtVulkan("", "--width 32 --height 24 --spp 2 --depth 3 -q --stats " + stats.string());
  const double outer = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(stats));
  const auto& p = j.at("phases_seconds");
  double sum = 0;
  for (const char* name : {"startup", "parse", "scene", "engine_create", "flatten", "build", "render", "image_write"}) {
    ASSERT_TRUE(p.contains(name)) << name << " missing in " << p.dump();
    EXPECT_GE(p[name].get<double>(), 0.0) << name;
    sum += p[name].get<double>();
  }
  EXPECT_LE(sum, outer + 0.02) << p.dump();  // startup has the 10 ms resolution of /proc/self/stat
  EXPECT_LE(j.at("phase_device_seconds").get<double>(), p["engine_create"].get<double>());
  EXPECT_LE(j.at("phase_upload_seconds").get<double>(), p["build"].get<double>());
  EXPECT_GT(j.at("phase_pipeline_seconds").get<double>(), 0.0);  // the first render compiles its pipeline
  EXPECT_LE(j.at("phase_pipeline_seconds").get<double>() + j.at("phase_readback_seconds").get<double>(),
            p["render"].get<double>());
  EXPECT_LE(j.at("render_seconds").get<double>(), p["render"].get<double>());
  fs::remove(stats);
}

}  // namespace
