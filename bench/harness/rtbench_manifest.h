// manifest.json: what a results folder was measured on and with (machine, build, libraries,
// engines and their devices, references, runs). Kept as JSON text so the harness can merge into
// the manifest of an earlier run of the same folder.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace rtb::bench {

struct HostInfo {
  std::string hostname, cpuModel, os;
  unsigned logicalCores = 0;
  unsigned long long memoryBytes = 0;
};
HostInfo hostInfo();

// The manifest at `path`, an empty object when there is none. Throws rtb::Error (one line, naming
// the file) for one that is not JSON or whose known fields have the wrong types: refused up front,
// as a wrongly typed field would otherwise abort every later run on a JSON type error.
nlohmann::json readManifest(const std::string& path);

// Brings a manifest up to this run: host and build (with the commit and the code version the
// harness keys on), machine, times, the engines of this binary and the notes of this sweep
// ((engine, note)); "references", "scenes" and "runs" exist afterwards.
void stampManifest(nlohmann::json& manifest, const std::string& commit, const std::string& codeVersion,
                   const std::string& machine, const std::vector<std::pair<std::string, std::string>>& notes);

// The fields of manifest.json that describe this binary and host (an object as JSON text).
std::string hostAndBuildJson();

// The GPU summary of `vulkaninfo --summary` (device name, driver, API version) as a JSON object
// text, or "{}" when the tool is missing or prints nothing useful.
std::string vulkaninfoSummaryJson();

// The commit this binary was built from, "-dirty" when tracked files differed from it; when the
// build knew none (no git), $RTB_GIT_COMMIT, else "unknown".
std::string buildCommit();
// Hash of the sources that change images or timings (cmake/code_version.cmake lists them): rows and
// references of one code version are never mixed with another's.
std::string builtCodeVersion();

// UTC time as 2024-01-31T12:34:56Z.
std::string utcNow();

}  // namespace rtb::bench
