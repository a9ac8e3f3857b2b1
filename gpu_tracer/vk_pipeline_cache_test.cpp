// The pipeline cache's header check (the Vulkan spec's VkPipelineCacheHeaderVersionOne) and its
// round trip through a file on the first device there is.
#include "vk_pipeline_cache.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"
#include "vulkan_engine.h"

namespace rtb::vk {
namespace {

constexpr std::uint8_t kUuid[VK_UUID_SIZE] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};

std::vector<std::uint8_t> header(std::uint32_t vendor, std::uint32_t device, const std::uint8_t (&uuid)[VK_UUID_SIZE],
                                 std::size_t extra = 64) {
  VkPipelineCacheHeaderVersionOne h{};
  h.headerSize = sizeof h;
  h.headerVersion = VK_PIPELINE_CACHE_HEADER_VERSION_ONE;
  h.vendorID = vendor, h.deviceID = device;
  std::memcpy(h.pipelineCacheUUID, uuid, VK_UUID_SIZE);
  std::vector<std::uint8_t> v(sizeof h + extra, 0xab);
  std::memcpy(v.data(), &h, sizeof h);
  return v;
}

TEST(PipelineCacheHeader, AcceptsThisDevicesHeader) {
  const auto v = header(0x10de, 0x2330, kUuid);
  EXPECT_EQ(pipelineCacheHeaderProblem(v.data(), v.size(), 0x10de, 0x2330, kUuid), "");
}

TEST(PipelineCacheHeader, RejectsTruncatedForeignAndCorrupt) {
  const auto v = header(0x10de, 0x2330, kUuid);
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), 31, 0x10de, 0x2330, kUuid), "");        // truncated header
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), v.size(), 0x1002, 0x2330, kUuid), "");  // another vendor
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), v.size(), 0x10de, 0x2331, kUuid), "");  // another device
  std::uint8_t other[VK_UUID_SIZE] = {};
  EXPECT_NE(pipelineCacheHeaderProblem(v.data(), v.size(), 0x10de, 0x2330, other), "");  // another driver
  auto bad = v;
  bad[4] = 2;  // header version
  EXPECT_NE(pipelineCacheHeaderProblem(bad.data(), bad.size(), 0x10de, 0x2330, kUuid), "");
  bad = v;
  bad[0] = 200;  // header size beyond the file
  EXPECT_NE(pipelineCacheHeaderProblem(bad.data(), 100, 0x10de, 0x2330, kUuid), "");
  std::vector<std::uint8_t> junk(4096, 0x5a);
  EXPECT_NE(pipelineCacheHeaderProblem(junk.data(), junk.size(), 0x10de, 0x2330, kUuid), "");
}

TEST(PipelineCacheFile, RoundTripsAndIgnoresACorruptFile) {
  std::unique_ptr<Context> ctx;
  try {
    ctx = std::make_unique<Context>(-1);
  } catch (const Error& e) {
    GTEST_SKIP() << "no Vulkan device: " << e.what();
  }
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("rtb_pipeline_cache_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::string path;
  {
    PipelineCacheFile c(*ctx, 42, dir.string());
    EXPECT_FALSE(c.loaded());
    EXPECT_EQ(c.warning(), "");
    c.save();
    path = c.path();
    EXPECT_TRUE(fs::exists(path)) << path;
    EXPECT_GE(fs::file_size(path), 32u);
  }
  {
    PipelineCacheFile c(*ctx, 42, dir.string());
    EXPECT_TRUE(c.loaded());
    EXPECT_EQ(c.warning(), "");
  }
  {
    PipelineCacheFile other(*ctx, 43, dir.string());  // another shader build: another file
    EXPECT_NE(other.path(), path);
    EXPECT_FALSE(other.loaded());
  }
  for (const std::size_t size : {std::size_t(7), std::size_t(4096)}) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << std::string(size, 'x');
    PipelineCacheFile c(*ctx, 42, dir.string());
    EXPECT_FALSE(c.loaded());
    EXPECT_NE(c.warning().find("ignoring pipeline cache"), std::string::npos) << c.warning();
    c.save();  // replaced by a valid one
    PipelineCacheFile again(*ctx, 42, dir.string());
    EXPECT_TRUE(again.loaded());
  }
  fs::remove_all(dir);
}

// The engine writes its pipelines to RTB_PIPELINE_CACHE_DIR, and a corrupt file there costs one
// warning, not the render.
TEST(PipelineCacheFile, EngineUsesItAndSurvivesACorruptOne) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("rtb_engine_cache_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ::setenv("RTB_PIPELINE_CACHE_DIR", dir.c_str(), 1);
  const FlatScene scene = flatten(makeBuiltinScene("still-life"));
  RenderSettings s;
  s.width = 8, s.height = 6, s.spp = 1, s.maxDepth = 2;
  auto render = [&] {
    auto e = makeVulkanEngine(EngineOptions{});
    e->build(scene);
    return e->render(s, {});
  };
  RenderResult first;
  try {
    first = render();
  } catch (const Error& e) {
    ::unsetenv("RTB_PIPELINE_CACHE_DIR");
    GTEST_SKIP() << "no Vulkan device: " << e.what();
  }
  std::vector<fs::path> files;
  for (const auto& f : fs::recursive_directory_iterator(dir))
    if (f.is_regular_file()) files.push_back(f.path());
  ASSERT_EQ(files.size(), 1u) << "one cache file for one device and shader build";
  std::ofstream(files[0], std::ios::binary | std::ios::trunc) << std::string(100, '\x7f');
  ::testing::internal::CaptureStderr();
  const RenderResult second = render();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("ignoring pipeline cache"), std::string::npos) << err;
  EXPECT_EQ(second.image.rgb, first.image.rgb);
  // Rewritten from the driver's data: a version-one header again.
  std::ifstream in(files[0], std::ios::binary);
  std::uint32_t head[2] = {};
  in.read(reinterpret_cast<char*>(head), sizeof head);
  EXPECT_EQ(head[0], 32u);
  EXPECT_EQ(head[1], std::uint32_t(VK_PIPELINE_CACHE_HEADER_VERSION_ONE));
  ::unsetenv("RTB_PIPELINE_CACHE_DIR");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rtb::vk
