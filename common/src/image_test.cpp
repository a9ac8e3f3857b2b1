#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#ifdef RTB_WITH_OIIO
#include <OpenImageIO/imageio.h>
#endif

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
  for (const auto& e : fs::directory_iterator(tempDir()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos);
}

TEST(Image, TruncatedPfmIsRejected) {
  const Image a = ramp(8, 8);
  const std::string p = (tempDir() / "t.pfm").string();
  writeImage(a, p);
  fs::resize_file(p, fs::file_size(p) - 10);
  EXPECT_THROW(readImage(p), Error);
}

// docs/robustness.md: a PFM whose scale token runs to the end of the file has no raster;
// the old reader's offset became -1 and the size check wrapped (a heap-buffer-overflow).
TEST(Image, PfmWhoseHeaderRunsToTheEndIsRejected) {
  for (const std::string& text : {std::string("PF\n1 1\n-1") + std::string(45, '0'), std::string("PF\n1 1\n-1"),
                                  std::string("PF\n1 1"), std::string("PF\n1 1\n-1\n") + std::string(11, 'x')}) {
    const std::string p = (tempDir() / "end.pfm").string();
    std::ofstream(p, std::ios::binary) << text;
    EXPECT_THROW(readImage(p), Error) << text.size() << " bytes";
  }
}

// Inputs that are not regular files are refused before they are read: a folder, /dev/zero (it
// never ends), a FIFO (it would block).
TEST(Image, ReadsOnlyRegularFiles) {
  fs::create_directories(tempDir() / "dir.pfm");
  fs::remove(tempDir() / "zero.pfm");
  fs::create_symlink("/dev/zero", tempDir() / "zero.pfm");
  for (const char* name : {"dir.pfm", "zero.pfm"}) {
    try {
      readImage((tempDir() / name).string());
      ADD_FAILURE() << name << " was read";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
    }
  }
}

#ifdef RTB_WITH_OIIO
// Grey+alpha is grey: the old reader took channels (0, 1, 1), i.e. (grey, alpha, alpha).
TEST(Image, GreyAlphaPngReadsAsGrey) {
  const std::string p = (tempDir() / "ga.png").string();
  {
    auto out = OIIO::ImageOutput::create(p);
    ASSERT_TRUE(out);
    OIIO::ImageSpec spec(3, 2, 2, OIIO::TypeDesc::UINT8);
    spec.alpha_channel = 1;
    ASSERT_TRUE(out->open(p, spec));
    std::vector<std::uint8_t> px = {51, 255, 102, 255, 153, 255, 204, 255, 0, 255, 255, 255};
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
    ASSERT_TRUE(out->close());
  }
  const Image img = readImage(p);
  ASSERT_EQ(img.width, 3u);
  const float grey[6] = {0.2f, 0.4f, 0.6f, 0.8f, 0.0f, 1.0f};
  for (std::size_t k = 0; k < 6; ++k)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.rgb[3 * k + c], grey[k], 1e-6f) << "pixel " << k << " channel " << c;
}
#endif

TEST(Image, CountsNonFiniteValues) {
  Image a(2, 2);
  a.rgb[1] = NAN;
  a.rgb[5] = INFINITY;
  EXPECT_EQ(a.nonFiniteCount(), 2u);
}

}  // namespace
}  // namespace rtb
