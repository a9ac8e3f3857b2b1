#include "rtb/flip.h"

#include <algorithm>
#include <cmath>

#include "rtb/error.h"

namespace rtb {
namespace {

struct Vec3 {
  double x, y, z;
};

// Linear sRGB (D65) <-> CIE XYZ, with the matrices of the paper's reference code.
Vec3 linrgbToXyz(Vec3 c) {
  return {(10135552.0 / 24577794.0) * c.x + (8788810.0 / 24577794.0) * c.y + (4435075.0 / 24577794.0) * c.z,
          (2613072.0 / 12288897.0) * c.x + (8788810.0 / 12288897.0) * c.y + (887015.0 / 12288897.0) * c.z,
          (1425312.0 / 73733382.0) * c.x + (8788810.0 / 73733382.0) * c.y + (70074185.0 / 73733382.0) * c.z};
}
Vec3 xyzToLinrgb(Vec3 c) {
  return {3.241003275 * c.x - 1.537398934 * c.y - 0.498615861 * c.z,
          -0.969224334 * c.x + 1.875930071 * c.y + 0.041554224 * c.z,
          0.055639423 * c.x - 0.204011202 * c.y + 1.057148933 * c.z};
}
// The reference white is the XYZ of linear RGB (1, 1, 1).
const Vec3 kWhite = linrgbToXyz({1, 1, 1});

// YCxCz: the opponent space in which the contrast sensitivity filters apply (a linearized L*a*b*).
Vec3 xyzToYcxcz(Vec3 c) {
  const double x = c.x / kWhite.x, y = c.y / kWhite.y, z = c.z / kWhite.z;
  return {116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)};
}
Vec3 ycxczToXyz(Vec3 c) {
  const double y = (c.x + 16.0) / 116.0, cx = c.y / 500.0, cz = c.z / 200.0;
  return {(y + cx) * kWhite.x, y * kWhite.y, (y - cz) * kWhite.z};
}
Vec3 xyzToLab(Vec3 c) {
  const double delta = 6.0 / 29.0, d3 = delta * delta * delta, factor = 1.0 / (3.0 * delta * delta);
  auto f = [&](double v) { return v > d3 ? std::cbrt(v) : factor * v + 4.0 / 29.0; };
  const double x = f(c.x / kWhite.x), y = f(c.y / kWhite.y), z = f(c.z / kWhite.z);
  return {116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)};
}
// Hunt effect: chroma is less visible at low luminance.
Vec3 huntAdjust(Vec3 lab) { return {lab.x, 0.01 * lab.x * lab.y, 0.01 * lab.x * lab.z}; }
Vec3 linrgbToHuntLab(Vec3 c) { return huntAdjust(xyzToLab(linrgbToXyz(c))); }
// HyAB: city-block lightness difference plus Euclidean chroma difference.
double hyab(Vec3 a, Vec3 b) {
  return std::abs(a.x - b.x) + std::sqrt((a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

// scipy's 'symm' boundary (reflection that repeats the edge sample), also for kernels wider than
// the image.
int reflectIndex(int i, int n) {
  const int period = 2 * n;
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - 1 - i;
}

// out = in convolved with kx along rows and with ky along columns; kernels have odd length 2r+1.
using Plane = std::vector<double>;
Plane convolveSeparable(const Plane& in, int w, int h, const std::vector<double>& kx, const std::vector<double>& ky) {
  const int rx = int(kx.size()) / 2, ry = int(ky.size()) / 2;
  Plane tmp(in.size()), out(in.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int k = -rx; k <= rx; ++k) s += kx[k + rx] * in[std::size_t(y) * w + reflectIndex(x - k, w)];
      tmp[std::size_t(y) * w + x] = s;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int k = -ry; k <= ry; ++k) s += ky[k + ry] * tmp[std::size_t(reflectIndex(y - k, h)) * w + x];
      out[std::size_t(y) * w + x] = s;
    }
  return out;
}

// Contrast sensitivity functions as sums of Gaussians in the spatial domain (paper §3.1):
// S(r) = a1 sqrt(pi/b1) exp(-pi^2 r^2/b1) + a2 sqrt(pi/b2) exp(-pi^2 r^2/b2), r in degrees.
struct Csf {
  double a1, b1, a2, b2;
};
constexpr Csf kCsfA{1.0, 0.0047, 0.0, 1e-5}, kCsfRg{1.0, 0.0053, 0.0, 1e-5}, kCsfBy{34.1, 0.04, 13.5, 0.025};

// Filters a channel with its CSF, normalized to unit sum over the (2r+1)^2 support. Each Gaussian
// term is separable, so the 2D filter is a weighted sum of separable passes.
Plane csfFilter(const Plane& in, int w, int h, const Csf& csf, double ppd) {
  const double maxB = std::max({kCsfA.b1, kCsfA.b2, kCsfRg.b1, kCsfRg.b2, kCsfBy.b1, kCsfBy.b2});
  const int r = int(std::ceil(3.0 * std::sqrt(maxB / (2.0 * kPi * kPi)) * ppd));
  const double dx = 1.0 / ppd;
  auto gaussian = [&](double b) {
    std::vector<double> g(2 * r + 1);
    for (int i = -r; i <= r; ++i) g[i + r] = std::exp(-kPi * kPi * (i * dx) * (i * dx) / b);
    return g;
  };
  auto sum = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s;
  };
  const std::vector<double> g1 = gaussian(csf.b1);
  const double w1 = csf.a1 * std::sqrt(kPi / csf.b1), s1 = sum(g1);
  Plane out = convolveSeparable(in, w, h, g1, g1);
  double total = w1 * s1 * s1;
  for (double& v : out) v *= w1;
  if (csf.a2 != 0.0) {
    const std::vector<double> g2 = gaussian(csf.b2);
    const double w2 = csf.a2 * std::sqrt(kPi / csf.b2), s2 = sum(g2);
    const Plane second = convolveSeparable(in, w, h, g2, g2);
    for (std::size_t i = 0; i < out.size(); ++i) out[i] += w2 * second[i];
    total += w2 * s2 * s2;
  }
  for (double& v : out) v /= total;
  return out;
}

// Edge (first derivative of a Gaussian) and point (second derivative) detectors (paper §3.2), with
// positive weights normalized to sum to 1 and negative ones to -1. Returns the gradient magnitude
// of each feature: |(conv with Gx, conv with Gy)|.
struct Features {
  Plane edges, points;
};
Features detectFeatures(const Plane& y, int w, int h, double ppd) {
  const double sd = 0.5 * 0.082 * ppd;  // half the peak-to-trough width of human edge detection
  const int r = int(std::ceil(3.0 * sd));
  std::vector<double> g(2 * r + 1), edge(2 * r + 1), point(2 * r + 1);
  double gSum = 0;
  for (int i = -r; i <= r; ++i) {
    g[i + r] = std::exp(-double(i) * i / (2.0 * sd * sd));
    gSum += g[i + r];
    edge[i + r] = -i * g[i + r];
    point[i + r] = (double(i) * i / (sd * sd) - 1.0) * g[i + r];
  }
  // The 2D kernel is f(x) g(y); its positive (negative) weights sum to the 1D positive (negative)
  // sum times sum(g), so normalizing f's two signs separately and g to unit sum is the same thing.
  auto normalizeSigns = [](std::vector<double>& f) {
    double pos = 0, neg = 0;
    for (double v : f) (v > 0 ? pos : neg) += v;
    for (double& v : f) v = v > 0 ? v / pos : v < 0 ? v / -neg : 0.0;
  };
  normalizeSigns(edge);
  normalizeSigns(point);
  for (double& v : g) v /= gSum;
  auto magnitude = [&](const std::vector<double>& f) {
    const Plane fx = convolveSeparable(y, w, h, f, g), fy = convolveSeparable(y, w, h, g, f);
    Plane m(y.size());
    for (std::size_t i = 0; i < m.size(); ++i) m[i] = std::sqrt(fx[i] * fx[i] + fy[i] * fy[i]);
    return m;
  };
  return {magnitude(edge), magnitude(point)};
}

struct Prepared {
  Plane ycxcz[3];
  Plane luminance;  // normalized achromatic channel (Y + 16) / 116
};
Prepared prepare(const Image& img) {
  Prepared p;
  const std::size_t n = img.pixelCount();
  for (auto& c : p.ycxcz) c.resize(n);
  p.luminance.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto clamp01 = [](float v) { return std::isfinite(v) ? std::clamp(double(v), 0.0, 1.0) : 1.0; };
    const Vec3 rgb{clamp01(img.rgb[3 * i]), clamp01(img.rgb[3 * i + 1]), clamp01(img.rgb[3 * i + 2])};
    const Vec3 o = xyzToYcxcz(linrgbToXyz(rgb));
    p.ycxcz[0][i] = o.x, p.ycxcz[1][i] = o.y, p.ycxcz[2][i] = o.z;
    p.luminance[i] = (o.x + 16.0) / 116.0;
  }
  return p;
}

// Colour pipeline output: CSF-filtered image, clamped to the RGB cube, in Hunt-adjusted L*a*b*.
std::vector<Vec3> filteredLab(const Prepared& p, int w, int h, double ppd) {
  const Plane a = csfFilter(p.ycxcz[0], w, h, kCsfA, ppd);
  const Plane rg = csfFilter(p.ycxcz[1], w, h, kCsfRg, ppd);
  const Plane by = csfFilter(p.ycxcz[2], w, h, kCsfBy, ppd);
  std::vector<Vec3> lab(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    Vec3 rgb = xyzToLinrgb(ycxczToXyz({a[i], rg[i], by[i]}));
    rgb = {std::clamp(rgb.x, 0.0, 1.0), std::clamp(rgb.y, 0.0, 1.0), std::clamp(rgb.z, 0.0, 1.0)};
    lab[i] = linrgbToHuntLab(rgb);
  }
  return lab;
}

}  // namespace

FlipResult computeFlip(const Image& reference, const Image& test, const FlipOptions& options) {
  if (reference.width != test.width || reference.height != test.height)
    throw Error("FLIP: image sizes differ (" + std::to_string(reference.width) + "x" +
                std::to_string(reference.height) + " vs " + std::to_string(test.width) + "x" +
                std::to_string(test.height) + ")");
  if (reference.pixelCount() == 0) throw Error("FLIP: empty images");
  const int w = int(reference.width), h = int(reference.height);
  const double ppd = options.pixelsPerDegree;
  constexpr double qc = 0.7, qf = 0.5, pc = 0.4, pt = 0.95;

  const Prepared pr = prepare(reference), pt_ = prepare(test);
  const std::vector<Vec3> labR = filteredLab(pr, w, h, ppd), labT = filteredLab(pt_, w, h, ppd);
  const Features fr = detectFeatures(pr.luminance, w, h, ppd), ft = detectFeatures(pt_.luminance, w, h, ppd);

  // The largest colour difference, green vs blue, maps to 1; errors below pc*cmax are spread over
  // [0, pt] and the rest over (pt, 1].
  const double cmax = std::pow(hyab(linrgbToHuntLab({0, 1, 0}), linrgbToHuntLab({0, 0, 1})), qc);
  const double pcmax = pc * cmax;

  FlipResult result;
  result.errorMap.resize(labR.size());
  double sum = 0;
  for (std::size_t i = 0; i < labR.size(); ++i) {
    const double e = std::pow(hyab(labR[i], labT[i]), qc);
    const double ec = e < pcmax ? pt / pcmax * e : pt + (e - pcmax) / (cmax - pcmax) * (1.0 - pt);
    const double df = std::max(std::abs(fr.edges[i] - ft.edges[i]), std::abs(fr.points[i] - ft.points[i]));
    const double ef = std::pow(df / std::sqrt(2.0), qf);
    const double flip = std::pow(ec, 1.0 - ef);
    result.errorMap[i] = float(flip);
    sum += flip;
  }
  result.mean = sum / double(labR.size());
  return result;
}

double flipMean(const Image& reference, const Image& test, const FlipOptions& options) {
  return computeFlip(reference, test, options).mean;
}

}  // namespace rtb
