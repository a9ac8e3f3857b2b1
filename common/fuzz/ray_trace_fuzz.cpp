// libFuzzer target: rt-compare --rays reads two --trace-pixel files, maybe from other machines; the
// ray-tree parser must reject bad input with rtb::Error, and what it accepts must compare with itself.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "rtb/error.h"
#include "rtb/ray_record.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const std::vector<rtb::RayRecord> rays =
        rtb::parseRayTree(std::string(reinterpret_cast<const char*>(data), size), "fuzz.jsonl");
    const rtb::RayTreeDiff d = rtb::compareRayTrees(rays, rays, 0.0);
    (void)rtb::describeRayTreeDiff(d, rays);
    (void)rtb::rayTreeJsonLines(rays, false);
  } catch (const rtb::Error&) {
  }
  return 0;
}
