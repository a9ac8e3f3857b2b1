// Image provenance: attributes written into EXR headers and PNG text chunks read back, by our
// reader and (EXR) by OpenImageIO directly, so they are real header entries.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#ifdef RTB_WITH_OIIO
#include <OpenImageIO/imageio.h>
#endif

#include "rtb/image.h"
#include "rtb/provenance.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

fs::path tempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  fs::path d = fs::temp_directory_path() / ("rtb_meta_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

const ImageAttribute* find(const std::vector<ImageAttribute>& all, const std::string& name) {
  for (const ImageAttribute& a : all)
    if (a.name == name) return &a;
  return nullptr;
}

WriteOptions sample() {
  WriteOptions o;
  o.attributes = {{"rtb:engine", std::string("embree")},
                  {"rtb:spp", std::int64_t(16)},
                  {"rtb:render_seconds", 0.125},
                  {"rtb:rays_total", std::int64_t(5000000000)}};
  return o;
}

TEST(ImageAttributes, TextIsShortestRoundTrip) {
  EXPECT_EQ(ImageAttribute({"a", 0.1}).text(), "0.1");
  EXPECT_EQ(ImageAttribute({"a", std::int64_t(-3)}).text(), "-3");
  EXPECT_EQ(ImageAttribute({"a", std::string("x y")}).text(), "x y");
}

TEST(ImageAttributes, PfmAndPpmHaveNone) {
  const fs::path d = tempDir();
  Image img(3, 2);
  for (const char* name : {"a.pfm", "a.ppm"}) {
    writeImage(img, (d / name).string(), sample());
    EXPECT_FALSE(imageFormatKeepsAttributes(name));
    EXPECT_TRUE(readImageAttributes((d / name).string()).empty()) << name;
  }
  fs::remove_all(d);
}

TEST(ImageAttributes, FloatFormats) {
  EXPECT_TRUE(imageFormatIsFloat("x.EXR"));
  EXPECT_TRUE(imageFormatIsFloat("x.pfm"));
  EXPECT_FALSE(imageFormatIsFloat("x.png"));
  EXPECT_FALSE(imageFormatIsFloat("x.ppm"));
}

#ifdef RTB_WITH_OIIO
TEST(ImageAttributes, ExrHeaderKeepsTypes) {
  const fs::path d = tempDir();
  const std::string p = (d / "a.exr").string();
  Image img(3, 2);
  writeImage(img, p, sample());
  const std::vector<ImageAttribute> back = readImageAttributes(p);
  ASSERT_NE(find(back, "rtb:engine"), nullptr);
  EXPECT_EQ(std::get<std::string>(find(back, "rtb:engine")->value), "embree");
  ASSERT_NE(find(back, "rtb:spp"), nullptr);
  EXPECT_EQ(std::get<std::int64_t>(find(back, "rtb:spp")->value), 16);
  ASSERT_NE(find(back, "rtb:render_seconds"), nullptr);
  EXPECT_EQ(std::get<double>(find(back, "rtb:render_seconds")->value), 0.125);
  // Beyond EXR's 32-bit integers: kept exactly, as text.
  ASSERT_NE(find(back, "rtb:rays_total"), nullptr);
  EXPECT_EQ(find(back, "rtb:rays_total")->text(), "5000000000");

  // OpenImageIO itself sees them in the header.
  auto in = OIIO::ImageInput::open(p);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().get_string_attribute("rtb:engine"), "embree");
  EXPECT_EQ(in->spec().get_int_attribute("rtb:spp"), 16);
  fs::remove_all(d);
}

TEST(ImageAttributes, PngTextChunks) {
  const fs::path d = tempDir();
  const std::string p = (d / "a.png").string();
  Image img(3, 2);
  writeImage(img, p, sample());
  const std::vector<ImageAttribute> back = readImageAttributes(p);
  ASSERT_NE(find(back, "rtb:engine"), nullptr);
  EXPECT_EQ(find(back, "rtb:engine")->text(), "embree");
  ASSERT_NE(find(back, "rtb:spp"), nullptr);
  EXPECT_EQ(find(back, "rtb:spp")->text(), "16");
  ASSERT_NE(find(back, "rtb:render_seconds"), nullptr);
  EXPECT_EQ(find(back, "rtb:render_seconds")->text(), "0.125");
  fs::remove_all(d);
}
#endif

TEST(ImageAttributes, ProvenanceNamesTheRender) {
  RenderSettings s;
  s.spp = 3, s.seed = 9, s.bias = 0.001f;
  RenderResult r;
  r.engine = "naive", r.renderSeconds = 0.5;
  const std::vector<ImageAttribute> a = renderProvenance("rt-naive", "pen-glass", s, r);
  EXPECT_EQ(find(a, "rtb:spp")->text(), "3");
  EXPECT_EQ(find(a, "rtb:seed")->text(), "9");
  EXPECT_EQ(find(a, "rtb:bias")->text(), "0.001");
  EXPECT_EQ(find(a, "rtb:engine")->text(), "naive");
  EXPECT_FALSE(find(a, "rtb:commit")->text().empty());
}

}  // namespace
}  // namespace rtb
