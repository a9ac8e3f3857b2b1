#include "rtb/provenance.h"

#include <charconv>
#include <ctime>
#include <utility>

#include "rtb_git_commit.h"  // generated at every build: RTBENCH_GIT_COMMIT

namespace rtb {

std::string builtFromCommit() { return RTBENCH_GIT_COMMIT; }

std::vector<ImageAttribute> renderProvenance(const std::string& program, const std::string& sceneSpec,
                                             const RenderSettings& s, const RenderResult& r, float minWeight) {
  // The bias as the user gave it (the float's shortest decimal), not its double expansion.
  char bias[32];
  const auto end = std::to_chars(bias, bias + sizeof bias, s.bias).ptr;
  char date[32] = "";
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  if (::gmtime_r(&now, &utc)) std::strftime(date, sizeof date, "%Y:%m:%d %H:%M:%S", &utc);  // TIFF/EXIF form
  using I = std::int64_t;
  std::vector<ImageAttribute> a = {
      {"Software", "rtbench 0.1.0 " + program},
      {"DateTime", std::string(date)},
      {"rtb:program", program},
      {"rtb:engine", r.engine},
      {"rtb:device", r.device},
      {"rtb:threads", I(r.threads)},
      {"rtb:scene", sceneSpec},
      {"rtb:width", I(s.width)},
      {"rtb:height", I(s.height)},
      {"rtb:spp", I(s.spp)},
      {"rtb:max_depth", I(s.maxDepth)},
      {"rtb:offset", std::string(s.offset == OffsetMode::Robust ? "robust" : "bias")},
      {"rtb:bias", std::string(bias, end)},
      {"rtb:seed", I(s.seed)},
      {"rtb:min_weight", double(minWeight)},
      {"rtb:build_seconds", r.buildSeconds},
      {"rtb:render_seconds", r.renderSeconds},
      {"rtb:wall_seconds", r.wallSeconds},
      {"rtb:rays_total", I(r.rays.total())},
      {"rtb:commit", builtFromCommit()},
  };
  // A crop's image is the window [x0,x1) x [y0,y1) of the width x height render.
  if (!s.crop.whole())
    for (const auto& [name, v] : {std::pair{"rtb:crop_x0", s.crop.x0}, std::pair{"rtb:crop_x1", s.crop.x1},
                                  std::pair{"rtb:crop_y0", s.crop.y0}, std::pair{"rtb:crop_y1", s.crop.y1}})
      a.push_back({name, I(v)});
  // An engine that names no device (the CPU engines) gets no empty entry.
  std::erase_if(a, [](const ImageAttribute& x) { return x.text().empty(); });
  return a;
}

}  // namespace rtb
