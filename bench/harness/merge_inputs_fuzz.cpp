// libFuzzer target: what `rtbench merge` and a resumed run read from a results folder that may come
// from another machine, its rtbench.csv and its manifest.json (the first input byte picks which), must
// be refused with rtb::Error or read, never crash. Both are read from a file, as they are in use.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "rtb/error.h"
#include "rtbench_manifest.h"
#include "rtbench_table.h"

namespace {
const std::string& scratch() {
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("rtb_fuzz_merge_" + std::to_string(::getpid()))).string();
  return path;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  {
    std::ofstream out(scratch(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
  }
  try {
    if (data[0] & 1) {
      rtb::bench::ResultTable t;
      t.load(scratch());
      (void)t.toCsv();
    } else {
      (void)rtb::bench::readManifest(scratch()).dump();
    }
  } catch (const rtb::Error&) {
  }
  return 0;
}
