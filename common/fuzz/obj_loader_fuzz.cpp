// libFuzzer target: the OBJ loader (our reader and its checks) must reject bad input with
// rtb::Error, never crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const rtb::Mesh m = rtb::parseObj(std::string(reinterpret_cast<const char*>(data), size), "fuzz.obj");
    rtb::Scene s;
    s.meshes.push_back(m);
    s.materials.emplace_back();
    rtb::validateScene(s, "fuzz.obj");
    (void)rtb::flatten(s);
  } catch (const rtb::Error&) {
  }
  return 0;
}
