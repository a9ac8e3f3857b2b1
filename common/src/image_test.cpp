#include <gtest/gtest.h>

#include <filesystem>

#include "rtb/error.h"
#include "rtb/image.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

Image ramp(std::uint32_t w, std::uint32_t h) {
  Image img(w, h);
  for (std::uint32_t j = 0; j < h; ++j)
    for (std::uint32_t i = 0; i < w; ++i) img.set(i, j, {float(i) / w, float(j) / h, 0.123456789f * float(i + j)});
  return img;
}

fs::path tempDir() {
  fs::path d = fs::temp_directory_path() / ("rtb_image_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

TEST(Image, PfmRoundTripIsExact) {
  const Image a = ramp(7, 5);
  const std::string p = (tempDir() / "a.pfm").string();
  writeImage(a, p);
  const Image b = readImage(p);
  EXPECT_EQ(b.width, 7u);
  EXPECT_EQ(b.height, 5u);
  EXPECT_EQ(a.rgb, b.rgb);
}

#ifdef RTB_WITH_OIIO
TEST(Image, ExrRoundTripIsExactAndPngQuantizes) {
  const Image a = ramp(9, 4);
  const std::string exr = (tempDir() / "a.exr").string(), png = (tempDir() / "a.png").string();
  writeImage(a, exr);
  EXPECT_EQ(readImage(exr).rgb, a.rgb);
  writeImage(a, png);
  const Image b = readImage(png);
  for (std::size_t k = 0; k < a.rgb.size(); ++k)
    EXPECT_NEAR(b.rgb[k], std::min(a.rgb[k], 1.0f), 0.5f / 255 + 1e-6f) << k;  // clamp, no gamma
}
#endif

TEST(Image, FailedWritesLeaveNoFile) {
  const Image a = ramp(3, 3);
  const fs::path missing = tempDir() / "no" / "such" / "dir" / "x.pfm";
  EXPECT_THROW(writeImage(a, missing.string()), Error);
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_THROW(writeImage(Image(), (tempDir() / "empty.pfm").string()), Error);
  EXPECT_THROW(readImage((tempDir() / "nope.pfm").string()), Error);
  // No temporary files left behind in the folder.
  for (const auto& e : fs::directory_iterator(tempDir())) EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos);
}

TEST(Image, TruncatedPfmIsRejected) {
  const Image a = ramp(8, 8);
  const std::string p = (tempDir() / "t.pfm").string();
  writeImage(a, p);
  fs::resize_file(p, fs::file_size(p) - 10);
  EXPECT_THROW(readImage(p), Error);
}

TEST(Image, CountsNonFiniteValues) {
  Image a(2, 2);
  a.rgb[1] = NAN;
  a.rgb[5] = INFINITY;
  EXPECT_EQ(a.nonFiniteCount(), 2u);
}

}  // namespace
}  // namespace rtb
