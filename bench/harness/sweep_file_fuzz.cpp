// libFuzzer target: the rtbench sweep-file parser must reject any input with rtb::Error, never
// crash (scripts/fuzz.sh sweep_file SECONDS).
#include <cstddef>
#include <cstdint>
#include <string>

#include "rtb/error.h"
#include "rtbench_sweep.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)rtb::bench::parseSweepJson(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const rtb::Error&) {
  }
  return 0;
}
