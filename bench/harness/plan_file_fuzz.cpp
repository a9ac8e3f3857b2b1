// libFuzzer target: a plan file (`rtbench plan --json`, read by --plan and plan --from) comes from
// other machines; its parser must reject any input with rtb::Error, never crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rtb/error.h"
#include "rtbench_shard.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)rtb::bench::parsePlanJson(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const rtb::Error&) {
  }
  return 0;
}
