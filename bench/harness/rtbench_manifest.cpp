#include "rtbench_manifest.h"

#include <sys/utsname.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/strict_json.h"
#include "rtb/host.h"
#include "rtb/provenance.h"
#include "rtbench_engines.h"

namespace rtb::bench {
namespace {

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n"), e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::string runCommand(const std::string& cmd) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) return {};
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), pipe.get())) out.append(buf.data(), n);
  return out;
}

}  // namespace

nlohmann::json readManifest(const std::string& path) {
  using nlohmann::json;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return json::object();
  json m;
  try {
    m = parseJsonStrict(readRegularFile(path, std::uint64_t(1) << 30), path);  // depth-limited, no duplicates
  } catch (const json::exception&) {  // a syntax error, or a number a double cannot hold
    throw Error(path + ": not valid JSON; move it away to start a new manifest");
  }
  const std::string away = "; move it away to start a new manifest";
  if (!m.is_object()) throw Error(path + ": expected a JSON object, found " + m.type_name() + away);
  // Earlier builds left a null entry for each reference that failed to render: nothing was stored.
  if (m.contains("references") && m["references"].is_object())
    for (auto it = m["references"].begin(); it != m["references"].end();)
      it = it->is_null() ? m["references"].erase(it) : std::next(it);
  for (const auto& [field, array] : std::initializer_list<std::pair<const char*, bool>>{{"runs", true},
                                                                                        {"engines", false},
                                                                                        {"references", false},
                                                                                        {"scenes", false},
                                                                                        {"host", false},
                                                                                        {"build", false},
                                                                                        {"libraries", false},
                                                                                        {"gpu", false}}) {
    if (!m.contains(field)) continue;
    const json& v = m[field];
    if (array ? !v.is_array() : !v.is_object())
      throw Error(path + ": \"" + field + "\" should be " + (array ? "a list" : "an object") + ", is " + v.type_name() +
                  away);
    for (const auto& [k, e] : v.items())
      if (std::string(field) != "host" && std::string(field) != "build" && std::string(field) != "libraries" &&
          std::string(field) != "gpu" && !e.is_object())
        throw Error(path + ": \"" + field + "\" entry " + k + " should be an object, is " + e.type_name() + away);
  }
  return m;
}

void stampManifest(nlohmann::json& manifest, const std::string& commit, const std::string& codeVersion,
                   const std::string& machine, const std::vector<std::pair<std::string, std::string>>& notes) {
  using nlohmann::json;
  const json hb = json::parse(hostAndBuildJson());
  for (const auto& [k, v] : hb.items()) manifest[k] = v;
  // One commit per run, in "runs"; the build's here.
  manifest["build"]["commit"] = commit;
  manifest["build"]["code_version"] = codeVersion;
  manifest.erase("git_commit");
  manifest["machine"] = machine;
  manifest["generator"] = "rtbench";
  if (!manifest.contains("created")) manifest["created"] = utcNow();
  manifest["updated"] = utcNow();
  json engines = manifest.value("engines", json::object());
  for (const EngineInfo& e : knownEngines()) {
    json& j = engines[e.spec];
    j["built"] = e.built;
    if (!e.note.empty()) j["note"] = e.note;
  }
  for (const auto& [spec, n] : notes) engines[spec]["note"] = n;
  manifest["engines"] = engines;
  if (!manifest.contains("references")) manifest["references"] = json::object();
  if (!manifest.contains("scenes")) manifest["scenes"] = json::object();
  if (!manifest.contains("runs")) manifest["runs"] = json::array();
}

HostInfo hostInfo() {
  HostInfo h;
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) == 0) h.hostname = name;
  h.cpuModel = cpuModelName();
  h.memoryBytes = memInfoBytes("MemTotal").value_or(0);
  h.logicalCores = std::thread::hardware_concurrency();
  utsname u{};
  if (uname(&u) == 0) h.os = std::string(u.sysname) + " " + u.release + " " + u.machine;
  std::ifstream osr("/etc/os-release");
  for (std::string line; std::getline(osr, line);)
    if (line.rfind("PRETTY_NAME=", 0) == 0) {
      std::string v = line.substr(12);
      if (v.size() >= 2 && v.front() == '"') v = v.substr(1, v.size() - 2);
      h.os = v + " (" + h.os + ")";
    }
  return h;
}

std::string hostAndBuildJson() {
  using nlohmann::json;
  const HostInfo h = hostInfo();
  json j;
  j["host"] = {{"hostname", h.hostname},
               {"cpu_model", h.cpuModel},
               {"logical_cores", h.logicalCores},
               {"memory_bytes", h.memoryBytes},
               {"os", h.os}};
  json libs = json::object();
  for (const auto& [name, version] : libraryVersions()) libs[name] = version;
  j["libraries"] = libs;
  j["build"] = {
      {"compiler", std::string(
#if defined(__clang__)
                       "clang "
#elif defined(__GNUC__)
                       "gcc "
#endif
                       ) +
                       __VERSION__},
#ifdef RTBENCH_BUILD_TYPE
      {"build_type", RTBENCH_BUILD_TYPE},
#endif
      {"commit", buildCommit()},
      {"code_version", builtCodeVersion()},
  };
  return j.dump();
}

std::string buildCommit() {
  const std::string built = builtFromCommit();
  if (built != "unknown") return built;
  const char* env = std::getenv("RTB_GIT_COMMIT");
  return env && *env ? std::string(env) : built;
}

std::string builtCodeVersion() {
#ifdef RTBENCH_CODE_VERSION
  return RTBENCH_CODE_VERSION;
#else
  return "unknown";
#endif
}

std::string vulkaninfoSummaryJson() {
  using nlohmann::json;
  const std::string text = runCommand("vulkaninfo --summary 2>/dev/null");
  json devices = json::array();
  json current;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = trim(line.substr(0, eq)), v = trim(line.substr(eq + 1));
    if (k == "apiVersion" && !current.empty() && current.contains("apiVersion")) {
      devices.push_back(current);
      current = json::object();
    }
    if (k == "apiVersion" || k == "driverVersion" || k == "deviceType" || k == "deviceName" || k == "driverName" ||
        k == "driverInfo" || k == "conformanceVersion")
      current[k] = v;
  }
  if (!current.empty()) devices.push_back(current);
  if (devices.empty()) return "{}";
  return json{{"source", "vulkaninfo --summary"}, {"devices", devices}}.dump();
}

std::string utcNow() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace rtb::bench
