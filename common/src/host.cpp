#include "rtb/host.h"

#include <fstream>

namespace rtb {

std::optional<std::uint64_t> memInfoBytes(const std::string& key) {
  std::ifstream in("/proc/meminfo");
  const std::string field = key + ":";
  std::string name;
  std::uint64_t kib = 0;
  while (in >> name >> kib) {
    if (name == field) return kib * 1024;
    in.ignore(256, '\n');  // the unit
  }
  return std::nullopt;
}

std::uint64_t availableMemoryBytes() { return memInfoBytes("MemAvailable").value_or(std::uint64_t(1) << 62); }

namespace {
std::string readCpuModelName() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon == std::string::npos) continue;
      const auto b = line.find_first_not_of(" \t\r\n", colon + 1), e = line.find_last_not_of(" \t\r\n");
      return b == std::string::npos ? std::string() : line.substr(b, e - b + 1);
    }
  return {};
}
}  // namespace

// Read once: every render reports it, and /proc/cpuinfo of a many-core machine is long.
std::string cpuModelName() {
  static const std::string model = readCpuModelName();
  return model;
}

}  // namespace rtb
