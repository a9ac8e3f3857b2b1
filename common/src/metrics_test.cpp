#include <gtest/gtest.h>

#include <cmath>

#include "rtb/error.h"
#include "rtb/metrics.h"

#ifdef RTB_WITH_OIIO
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#endif

namespace rtb {
namespace {

TEST(Metrics, KnownValues) {
  Image a(2, 1), b(2, 1);
  a.set(0, 0, {0.5f, 0.5f, 0.5f});
  b.set(0, 0, {0.5f, 0.5f, 0.5f});
  a.set(1, 0, {0.0f, 0.0f, 0.0f});
  b.set(1, 0, {0.1f, 0.0f, 0.3f});
  const ImageDiff d = compareImages(a, b, 0.2);
  const double mse = (0.01 + 0.09) / 6.0;
  EXPECT_NEAR(d.rmse, std::sqrt(mse), 1e-7);
  EXPECT_NEAR(d.psnr, 10 * std::log10(1 / mse), 1e-5);
  EXPECT_NEAR(d.maxAbs, 0.3, 1e-7);
  EXPECT_EQ(d.maxI, 1u);
  EXPECT_NEAR(d.meanAbs, 0.4 / 6.0, 1e-7);
  EXPECT_EQ(d.pixelsOver, 1u);
  EXPECT_TRUE(std::isinf(compareImages(a, a).psnr));
  EXPECT_THROW(compareImages(a, Image(1, 1)), Error);
}

TEST(Metrics, NonFiniteCountsAsTheLargestError) {
  Image a(1, 1), b(1, 1);
  b.rgb[0] = NAN;
  EXPECT_TRUE(std::isinf(compareImages(a, b).maxAbs));
  EXPECT_EQ(diffHeatmap(a, b).at(0, 0), glm::vec3(1, 0, 1));
}

TEST(Metrics, HeatmapRampEnds) {
  Image a(2, 1), b(2, 1);
  b.set(1, 0, {0.5f, 0, 0});
  const Image h = diffHeatmap(a, b);
  EXPECT_EQ(h.at(0, 0), glm::vec3(0));
  EXPECT_EQ(h.at(1, 0), glm::vec3(1, 0, 0));
  EXPECT_EQ(absDifference(a, b).at(1, 0), glm::vec3(0.5f, 0, 0));
}

#ifdef RTB_WITH_OIIO
TEST(Metrics, AgreesWithOpenImageIO) {
  Image a(16, 9), b(16, 9);
  for (std::size_t k = 0; k < a.rgb.size(); ++k) {
    a.rgb[k] = float(std::sin(double(k))) * 0.5f + 0.5f;
    b.rgb[k] = a.rgb[k] + float(std::cos(double(k) * 3.1)) * 0.05f;
  }
  OIIO::ImageSpec spec(16, 9, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf A(spec, a.rgb.data()), B(spec, b.rgb.data());
  const auto r = OIIO::ImageBufAlgo::compare(A, B, 0.03f, 0.01f);
  const ImageDiff d = compareImages(a, b, 0.03);
  EXPECT_NEAR(d.rmse, r.rms_error, 1e-6);
  // OIIO takes the images' largest value as the PSNR peak; ours is fixed at 1 (LDR images).
  EXPECT_NEAR(d.psnr, 20 * std::log10(1.0 / r.rms_error), 1e-4);
  EXPECT_NEAR(d.maxAbs, r.maxerror, 1e-6);
  EXPECT_NEAR(d.meanAbs, r.meanerror, 1e-6);
  EXPECT_EQ(int(d.maxI), r.maxx);
  EXPECT_EQ(int(d.maxJ), r.maxy);
}
#endif

}  // namespace
}  // namespace rtb
