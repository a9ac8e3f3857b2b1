// What the engines and the harness ask of the machine they run on, answered in one place.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

namespace rtb {

// Seconds of the steady clock from t0 to now: the one timer of render and build intervals.
inline double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A /proc/meminfo field in bytes (key without the colon, e.g. "MemAvailable", "MemTotal");
// nullopt when the file or the field cannot be read.
std::optional<std::uint64_t> memInfoBytes(const std::string& key);

// Host memory available now (MemAvailable; very large when unknown, so nothing is refused on a
// machine that does not say).
std::uint64_t availableMemoryBytes();

// The CPU's model name from /proc/cpuinfo, trimmed; empty when unknown.
std::string cpuModelName();

}  // namespace rtb
