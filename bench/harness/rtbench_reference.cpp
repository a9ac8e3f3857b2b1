#include "rtbench_reference.h"

#include <fstream>
#include <iostream>

#include "rtb/files.h"
#include "rtbench_manifest.h"
#include "rtbench_output.h"

namespace rtb::bench {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool namesEngine(const json& r) {
  return r.is_object() && r.value("engine", "") != "" && r.value("checksum", "") != "";
}

}  // namespace

// Folders written before the sidecar record existed have the record in the manifest only (saved
// after the image): it is trusted too, and copied into a sidecar. Either way the image must match
// the checksum its record holds.
const Image* ReferenceCache::find(const std::string& hash, const std::string& scene, std::string& engine) {
  json& refs = m_manifest["references"];
  if (auto it = m_images.find(hash); it != m_images.end()) {
    engine = refs.contains(hash) && refs[hash].is_object() ? refs[hash].value("engine", "") : "";
    return &it->second;
  }
  const fs::path file = imagePath(hash), sidecar = recordPath(hash);
  // No entry for a reference that is absent: a run whose references all fail must leave the
  // manifest as the next run can read it.
  if (!fs::exists(file)) return nullptr;
  const json entry = refs.contains(hash) ? refs[hash] : json();
  json record;
  try {
    std::ifstream in(sidecar);
    if (in) record = json::parse(in);
  } catch (const json::exception&) {
    record = json();
  }
  if (!namesEngine(record) && namesEngine(entry)) {
    record = entry;
    writeFileAtomic(sidecar.string(), record.dump(2) + "\n");
  }
  if (!namesEngine(record)) return nullptr;
  Image cached;
  if (!readImageMatching(file, record.value("checksum", ""), cached)) {
    std::cerr << "rtbench: " << fs::relative(file, m_out).string()
              << " does not match its recorded checksum (changed since it was rendered); rendering it again\n";
    return nullptr;
  }
  json& kept = refs[hash] = record;
  kept["last_used"] = utcNow();
  engine = kept.value("engine", "");
  std::cerr << "rtbench: reference " << hash << " for " << scene << " from the cache\n";
  return &(m_images[hash] = std::move(cached));
}

json referenceRecord(const SweepPoint& p, const RenderResult& r, const std::string& sceneHash,
                     const std::string& codeVersion, const std::string& commit) {
  const RenderSettings& rs = *p.reference;
  return {{"scene", p.scene},
          {"scene_hash", sceneHash},
          {"code_version", codeVersion},
          {"commit", commit},
          {"engine", r.engine},
          {"device", r.device},
          {"width", rs.width},
          {"height", rs.height},
          {"spp", rs.spp},
          {"max_depth", rs.maxDepth},
          {"offset", offsetName(rs.offset)},
          {"bias", rs.bias},
          {"seed", rs.seed},
          {"seed_from", "referenceSeed(" + std::to_string(p.seed) + "): an independent sample stream"},
          {"min_weight", p.referenceMinWeight},
          {"checksum", imageChecksum(r.image)},
          {"render_seconds", r.renderSeconds},
          {"rays_total", r.rays.total()},
          {"nonfinite_pixels", r.image.nonFiniteCount()},
          {"rendered", utcNow()},
          {"last_used", utcNow()}};
}

const Image& ReferenceCache::store(const std::string& hash, const Image& image, json record, bool png) {
  const fs::path file = imagePath(hash);
  fs::create_directories(file.parent_path());
  writeImage(image, file.string());
  if (png) {
    WriteOptions srgb;
    srgb.srgb = true;
    writeImage(image, (m_out / "reference" / (hash + ".png")).string(), srgb);
  }
  record["file"] = "reference/" + hash + ".pfm";
  m_manifest["references"][hash] = record;
  writeFileAtomic(recordPath(hash).string(), record.dump(2) + "\n");
  return m_images[hash] = image;
}

}  // namespace rtb::bench
