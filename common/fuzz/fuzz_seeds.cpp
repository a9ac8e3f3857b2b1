// Writes the fuzzers' seed corpora from our own scenes: rtb_fuzz_seeds OUT_DIR
// (OUT_DIR/geo, OUT_DIR/obj, OUT_DIR/json, OUT_DIR/image: a format byte, then an image file).
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "rtb/image.h"
#include "rtb/ray_record.h"
#include "rtb/scene_loaders.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: rtb_fuzz_seeds OUT_DIR\n");
    return 2;
  }
  namespace fs = std::filesystem;
  const fs::path out = argv[1];
  for (const char* d : {"geo", "obj", "json", "image"}) fs::create_directories(out / d);
  int n = 0;
  for (const char* name : {"mirror-box", "still-life"}) {
    const rtb::Scene s = rtb::makeBuiltinScene(name);
    for (const rtb::Mesh& m : s.meshes) {
      if (m.triangleCount() > 400) continue;  // keep seeds small: fuzzers mutate faster
      std::ofstream(out / "geo" / (std::to_string(n) + ".geo")) << rtb::geoText(m);
      std::ofstream(out / "obj" / (std::to_string(n) + ".obj")) << rtb::objText(m);
      ++n;
    }
  }
  std::ofstream(out / "json" / "full.json")
      << R"({"name": "seed", "camera": {"eye": [0, 1, 5], "target": [0, 0, 0], "fov": 40},
 "background": [0.2, 0.3, 0.4],
 "materials": {"floor": {"type": "diffuse", "albedo": [0.8, 0.8, 0.8], "pattern": {"type": "stripes", "angle": 45, "scale": 20}},
               "glass": {"type": "dielectric", "ior": 1.5}, "chrome": {"type": "mirror", "tint": [0.9, 0.9, 0.9]}},
 "meshes": [{"file": "quad.geo", "material": "floor"},
            {"file": "quad.geo", "material": "glass", "smooth": false, "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0.5,2,1]}],
 "lights": [{"type": "distant", "direction": [0, -1, -1], "intensity": 2}, {"type": "point", "position": [0, 3, 0], "intensity": 100}],
 "render": {"width": 64, "height": 48, "spp": 4, "max_depth": 5, "bias": 0.01, "offset": "robust"}})";
  std::ofstream(out / "json" / "min.json") << R"({"camera": {"camera_to_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]},
 "materials": {"m": {}}, "meshes": [{"file": "quad.geo", "material": "m"}]})";
  // The image reader's seeds: small images in every format this build writes, behind the byte
  // image_reader_fuzz reads as the format (0 pfm, 1 ppm, 2 png, 3 exr).
  rtb::Image img(5, 3);
  for (std::size_t k = 0; k < img.rgb.size(); ++k) img.rgb[k] = float(k % 7) / 6.0f;
  const char* const names[] = {"x.pfm", "x.ppm", "x.png", "x.exr"};
  for (int f = 0; f < 4; ++f) {
    if (!rtb::imageFormatSupported(names[f])) continue;
    std::ofstream(out / "image" / (std::to_string(f) + fs::path(names[f]).extension().string()), std::ios::binary)
        << char(f) << rtb::encodeImage(img, names[f]);
  }
  // The ray-trace parser's seed: a primary ray that hits, its shadow ray and a reflection that misses.
  fs::create_directories(out / "rays");
  std::vector<rtb::RayRecord> rays(3);
  rays[0].direction = {0, 0, -1}, rays[0].t = 2.5, rays[0].triangle = 1, rays[0].b1 = 0.25, rays[0].b2 = 0.5;
  rays[1].kind = rtb::RayKind::Shadow, rays[1].direction = {0, 1, 0}, rays[1].contribution = {0.1, 0.2, 0.3};
  rays[2].kind = rtb::RayKind::Reflection, rays[2].depth = 1, rays[2].weight = {0.5, 0.5, 0.5};
  rtb::linkRayTree(rays);
  std::ofstream(out / "rays" / "tree.jsonl") << rtb::rayTreeJsonLines(rays, true);
  std::printf("seeds: %d meshes, 2 scenes, 1 ray tree in %s\n", n, out.string().c_str());
  return 0;
}
