// The reference cache of an output folder: reference/<hash>.pfm with its record <hash>.json beside
// it, mirrored in the manifest's "references", and the images already read or rendered this run.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "rtb/image.h"
#include "rtb/render.h"
#include "rtbench_sweep.h"

namespace rtb::bench {

class ReferenceCache {
 public:
  // manifest: the folder's manifest.json, whose "references" this cache keeps (the caller saves it).
  ReferenceCache(std::filesystem::path out, nlohmann::json& manifest) : m_out(std::move(out)), m_manifest(manifest) {}

  // The reference of `hash` (of `scene`, for the messages), from memory or from the folder, and the
  // engine that rendered it; nullptr when it has to be rendered (absent, no record naming its
  // engine, or an image that differs from its record's checksum: said on stderr).
  const Image* find(const std::string& hash, const std::string& scene, std::string& engine);

  // Keeps a reference rendered now: its image (and an sRGB PNG when `png`), then its record (the
  // cache's commit marker, so it is written last) with "file" added, and the manifest's entry.
  const Image& store(const std::string& hash, const Image& image, nlohmann::json record, bool png);

  // Drops the images held in memory (the folder keeps them).
  void forget() { m_images.clear(); }

  std::filesystem::path imagePath(const std::string& hash) const { return m_out / "reference" / (hash + ".pfm"); }
  std::filesystem::path recordPath(const std::string& hash) const { return m_out / "reference" / (hash + ".json"); }

 private:
  std::filesystem::path m_out;
  nlohmann::json& m_manifest;
  std::map<std::string, Image> m_images;  // by hash
};

// The record of p's reference rendered as `r`: what it shows, by which build and engine, its
// checksum (the cache's test of the image), cost and when.
nlohmann::json referenceRecord(const SweepPoint& p, const RenderResult& r, const std::string& sceneHash,
                               const std::string& codeVersion, const std::string& commit);

}  // namespace rtb::bench
