// libFuzzer target: the JSON scene parser must reject bad input with rtb::Error, never crash.
// Mesh paths resolve in a folder holding one small quad.geo, so valid scenes reach the mesh loader.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace {
std::string baseDir() {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("rtb_fuzz_json_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::ofstream(d / "quad.geo") << "1 4 0 1 2 3 0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 0 0 1 0 0 1 0 0 1 0 0 1 0 1 1 0 1";
    return d.string();
  }();
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const rtb::Scene s =
        rtb::parseSceneJson(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json", baseDir());
    (void)rtb::flatten(s);
    (void)rtb::analyzeScene(s);
  } catch (const rtb::Error&) {
  }
  return 0;
}
