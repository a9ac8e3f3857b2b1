#include "rtbench_sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "rtb/cli.h"
#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/scene_loaders.h"
#include "rtb/strict_json.h"

namespace rtb::bench {
namespace {

using nlohmann::json;

// --min-time and --max-seconds-per-point, in a sweep file and as flags.
constexpr double kMaxSecondsOption = 86400;
std::string csvSeconds(double v) { return std::to_string(std::int64_t(v)); }

std::string formatFloat(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", double(v));
  return buf;
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.') ? c : '_';
  return out;
}

// The engine CLIs' own check (rtb/cli.h) of one value, set into otherwise valid settings, so that a
// sweep refuses exactly what rt-naive refuses, in its words.
void checked(const RenderSettings& s, const std::string& where) {
  try {
    checkRenderSettings(s);
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

std::uint32_t parseUint(const std::string& text, const std::string& flag) {
  std::size_t used = 0;
  unsigned long v = 0;
  try {
    v = std::stoul(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || text[0] == '-' || v > 0xffffffffUL)
    throw Error(flag + ": expected a non-negative integer, got '" + text + "'");
  return std::uint32_t(v);
}

std::pair<std::uint32_t, std::uint32_t> parseSize(const std::string& text, const std::string& flag) {
  const auto x = text.find('x');
  if (x == std::string::npos) throw Error(flag + ": expected WIDTHxHEIGHT (e.g. 320x240), got '" + text + "'");
  const std::uint32_t w = parseUint(text.substr(0, x), flag), h = parseUint(text.substr(x + 1), flag);
  RenderSettings s;
  s.width = w, s.height = h;
  checked(s, flag);
  return {w, h};
}

// JSON field readers: a scalar stands for a one-element list.
std::vector<std::string> strings(const json& v, const std::string& where) {
  std::vector<std::string> out;
  if (v.is_string()) return {v.get<std::string>()};
  if (!v.is_array()) throw Error(where + ": expected a string or a list of strings");
  for (const json& e : v) {
    if (!e.is_string()) throw Error(where + ": expected a string or a list of strings");
    out.push_back(e.get<std::string>());
  }
  return out;
}

// A JSON integer that fits 32 bits unsigned: nlohmann's get<std::uint32_t>() would wrap 2^32 to 0.
std::uint32_t uintValue(const json& e, const std::string& where) {
  if (!e.is_number_unsigned()) throw Error(where + ": expected a non-negative integer or a list of them");
  const std::uint64_t v = e.get<std::uint64_t>();
  if (v > 0xffffffffULL) throw Error(where + ": " + std::to_string(v) + " does not fit in 32 bits");
  return std::uint32_t(v);
}

std::vector<std::uint32_t> uints(const json& v, const std::string& where) {
  std::vector<std::uint32_t> out;
  if (!v.is_array()) return {uintValue(v, where)};
  for (const json& e : v) out.push_back(uintValue(e, where));  // elements read in place: no deep copy
  return out;
}

// One integer, or a list of exactly one.
std::uint32_t oneUint(const json& v, const std::string& where) {
  if (v.is_array() && v.size() != 1)
    throw Error(where + ": expected one non-negative integer, got a list of " + std::to_string(v.size()));
  return uintValue(v.is_array() ? v[0] : v, where);
}

void applyReference(const json& v, ReferenceSpec& ref, const std::string& where) {
  if (v.is_boolean()) {
    ref.enabled = v.get<bool>();
    return;
  }
  if (!v.is_object()) throw Error(where + ": expected false or an object {engine, spp, depth, offset}");
  for (const auto& [k, e] : v.items()) {
    const std::string at = where + "." + k;
    if (k == "enabled") {
      if (!e.is_boolean()) throw Error(at + ": expected true or false");
      ref.enabled = e.get<bool>();
    } else if (k == "engine") {
      if (!e.is_string()) throw Error(at + ": expected an engine name");
      ref.engine = e.get<std::string>();
    } else if (k == "spp") {
      ref.spp = oneUint(e, at);
    } else if (k == "depth") {
      ref.maxDepth = oneUint(e, at);
    } else if (k == "offset") {
      if (!e.is_string()) throw Error(at + ": expected \"bias\" or \"robust\"");
      ref.offset = parseOffset(e.get<std::string>(), at);
    } else if (k == "min_weight") {
      if (!e.is_number() || e.get<double>() < 0 || e.get<double>() > 1)
        throw Error(at + ": expected a number in [0, 1]");
      ref.minWeight = e.get<float>();
    } else if (k == "seed") {
      ref.seed = oneUint(e, at);
    } else {
      throw Error(at + ": unknown key (expected enabled, engine, spp, depth, offset, min_weight, seed)");
    }
  }
}

void applySweepFields(const json& obj, Sweep& s, const std::string& where, bool allowRunOptions) {
  for (const auto& [k, v] : obj.items()) {
    const std::string at = where + ": " + k;
    if (k == "scenes") {
      s.scenes = strings(v, at);
      // A NUL would end the name a file is opened by, and breaks every line that prints it.
      for (const std::string& scene : s.scenes)
        if (scene.find('\0') != std::string::npos) throw Error(at + ": a scene name contains a NUL character");
    } else if (k == "engines")
      s.engines = strings(v, at);
    else if (k == "sizes") {
      s.sizes.clear();
      for (const std::string& t : strings(v, at)) s.sizes.push_back(parseSize(t, at));
    } else if (k == "depths")
      s.depths = uints(v, at);
    else if (k == "spp")
      s.spp = uints(v, at);
    else if (k == "threads")
      s.threads = uints(v, at);
    else if (k == "offsets") {
      s.offsets.clear();
      for (const std::string& t : strings(v, at)) s.offsets.push_back(parseOffset(t, at));
    } else if (k == "bias") {
      if (!v.is_number()) throw Error(at + ": expected a number >= 0");
      checkBias(v.get<double>(), at);
      s.bias = v.get<float>() + 0.0f;  // -0 is 0: one point, one key
    } else if (k == "seed")
      s.seed = oneUint(v, at);
    else if (k == "reference")
      applyReference(v, s.reference, at);
    else if (k == "comment")
      continue;
    else if (allowRunOptions &&
             (k == "sweeps" || k == "repetitions" || k == "max_seconds_per_point" || k == "min_time" || k == "crops"))
      continue;
    else
      throw Error(at +
                  ": unknown key (expected scenes, engines, sizes, depths, spp, threads, offsets, "
                  "bias, seed, reference" +
                  std::string(allowRunOptions ? ", sweeps, repetitions, max_seconds_per_point, min_time, crops" : "") +
                  ")");
  }
  for (const auto& [name, empty] : {std::pair{"scenes", s.scenes.empty()},
                                    {"engines", s.engines.empty()},
                                    {"sizes", s.sizes.empty()},
                                    {"depths", s.depths.empty()},
                                    {"spp", s.spp.empty()},
                                    {"threads", s.threads.empty()},
                                    {"offsets", s.offsets.empty()}})
    if (empty) throw Error(where + ": " + name + " must not be empty");
  checkSweepValues(s, where + ": ");
}

}  // namespace

RenderSettings SweepPoint::settings() const {
  RenderSettings s;
  s.width = width, s.height = height, s.spp = spp, s.maxDepth = maxDepth;
  s.bias = bias, s.seed = seed, s.offset = offset;
  return s;
}

std::string SweepPoint::settingsKey() const {
  std::ostringstream o;
  o << "scene=" << scene << ";engine=" << engine << ";size=" << width << "x" << height << ";spp=" << spp
    << ";depth=" << maxDepth << ";offset=" << offsetName(offset) << ";threads=" << threads
    << ";bias=" << formatFloat(bias) << ";seed=" << seed;
  return o.str();
}

std::string SweepPoint::key() const {
  std::ostringstream o;
  o << settingsKey() << ";reference=";
  // The reference engine is not in the key: "auto" and the engine a shard pins it to render the same
  // image (the cache is keyed by settings alone), and the row's ref_engine names the one that did.
  if (reference)
    o << "spp:" << reference->spp << ",depth:" << reference->maxDepth << ",offset:" << offsetName(reference->offset)
      << ",min_weight:" << formatFloat(referenceMinWeight) << ",seed:" << reference->seed;
  else
    o << "none";
  o << ";machine=" << machine;
  return o.str();
}

std::string settingsKeyOf(const std::string& key) { return key.substr(0, key.rfind(";reference=")); }

std::string referencePartOf(const std::string& key) {
  const auto b = key.rfind(";reference="), e = key.rfind(";machine=");
  if (b == std::string::npos || e == std::string::npos || e < b) return "";
  return key.substr(b + 11, e - b - 11);
}

std::string currentKey(const std::string& key) {
  const std::string marker = ";reference=engine:";
  const auto b = key.rfind(marker);
  if (b == std::string::npos) return key;
  const auto comma = key.find(',', b + marker.size());
  if (comma == std::string::npos) return key;
  return key.substr(0, b + 11) + key.substr(comma + 1);
}

std::string SweepPoint::benchmarkName() const {
  std::ostringstream o;
  o << scene << "/" << engine << "/" << width << "x" << height << "/spp:" << spp << "/depth:" << maxDepth << "/"
    << offsetName(offset);
  if (threadsMatter && threads != 0) o << "/threads:" << threads;
  if (bias != 0.001f) o << "/bias:" << formatFloat(bias);
  if (seed != 0) o << "/seed:" << seed;
  return o.str();
}

std::string SweepPoint::fileStem() const {
  std::ostringstream o;
  o << sanitize(scene) << "_" << sanitize(engine) << "_" << width << "x" << height << "_s" << spp << "_d" << maxDepth
    << "_" << offsetName(offset) << "_t" << threads << "_" << fnv1aHex(key()).substr(0, 8);
  return o.str();
}

namespace {
SweepFile parseSweepDocument(const std::string& text, const std::string& where);
}  // namespace

// Every failure of the JSON library, not only syntax errors (a number too large for a double is
// out_of_range; a wrongly typed value is a type_error), becomes one rtb::Error naming the file
// (the sweep_file fuzzer's regression inputs: bench/harness/fuzz_regressions/).
SweepFile parseSweepJson(const std::string& text, const std::string& where) {
  try {
    return parseSweepDocument(text, where);
  } catch (const json::exception& e) {
    throw Error(where + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

namespace {
SweepFile parseSweepDocument(const std::string& text, const std::string& where) {
  const json doc = rtb::parseJsonStrict(text, where);
  if (!doc.is_object()) throw Error(where + ": expected a JSON object");
  SweepFile file;
  Sweep base;
  applySweepFields(doc, base, where, true);
  if (doc.contains("repetitions")) {
    if (!doc["repetitions"].is_number_unsigned() || doc["repetitions"].get<std::uint64_t>() < 1 ||
        doc["repetitions"].get<std::uint64_t>() > 1000)
      throw Error(where + ": repetitions: expected an integer in [1, 1000]");
    file.repetitions = doc["repetitions"].get<int>();
  }
  if (doc.contains("crops")) {
    if (!doc["crops"].is_number_unsigned() || doc["crops"].get<std::uint64_t>() > 4096)
      throw Error(where + ": crops: expected an integer in [0, 4096] (0: the hardware threads)");
    file.crops = doc["crops"].get<std::uint32_t>();
  }
  for (const char* k : {"max_seconds_per_point", "min_time"})
    if (doc.contains(k)) {
      // An hour a repetition is far beyond any benchmark; 1e308 would never end.
      if (!doc[k].is_number() || !(doc[k].get<double>() >= 0 && doc[k].get<double>() <= kMaxSecondsOption))
        throw Error(where + ": " + k + ": expected a number in [0, " + csvSeconds(kMaxSecondsOption) + "]");
      (std::string(k) == "min_time" ? file.minTime : file.maxSecondsPerPoint) = doc[k].get<double>();
    }
  if (doc.contains("sweeps")) {
    if (!doc["sweeps"].is_array() || doc["sweeps"].empty())
      throw Error(where + ": sweeps: expected a non-empty list of objects");
    for (std::size_t i = 0; i < doc["sweeps"].size(); ++i) {
      const json& e = doc["sweeps"][i];
      const std::string at = where + ": sweeps[" + std::to_string(i) + "]";
      if (!e.is_object()) throw Error(at + ": expected an object");
      Sweep s = base;
      applySweepFields(e, s, at, false);
      file.sweeps.push_back(s);
    }
  } else {
    file.sweeps.push_back(base);
  }
  return file;
}
}  // namespace

SweepFile loadSweepFile(const std::string& path) {
  // A regular file only: a FIFO would block the open forever.
  SweepFile file = parseSweepJson(readTextFile(path, std::uint64_t(16) << 20), path);
  // Scene files named in a sweep file are found beside it, as a scene file's meshes are found
  // beside the scene (a sweep run from its own folder keeps its keys unchanged).
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  for (Sweep& s : file.sweeps)
    for (std::string& scene : s.scenes) {
      const std::string ext = std::filesystem::path(scene).extension().string();
      const bool isFile = !isBuiltinScene(scene) && (ext == ".json" || ext == ".geo" || ext == ".obj");
      if (isFile && std::filesystem::path(scene).is_relative() && !dir.empty())
        scene = (dir / scene).lexically_normal().string();
    }
  return file;
}

void checkSceneSpecs(const std::vector<Sweep>& sweeps) {
  std::vector<std::string> names;
  for (const BuiltinSceneInfo& b : builtinScenes()) names.push_back(b.name);
  for (const Sweep& s : sweeps)
    for (const std::string& scene : s.scenes) {
      std::error_code ec;
      if (isBuiltinScene(scene) || std::filesystem::exists(scene, ec)) continue;
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
      const std::string near = closestFlag(scene, names);
      throw Error("scene '" + scene + "': no built-in scene of that name (" + list + ") and no such file" +
                  (near.empty() ? "" : "; did you mean '" + near + "'?"));
    }
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> parseSizes(const std::string& text, const std::string& flag) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
  for (const std::string& t : parseStringList(text)) out.push_back(parseSize(t, flag));
  if (out.empty()) throw Error(flag + ": expected WIDTHxHEIGHT[,WIDTHxHEIGHT...]");
  return out;
}

std::vector<std::uint32_t> parseUintList(const std::string& text, const std::string& flag) {
  std::vector<std::uint32_t> out;
  for (const std::string& t : parseStringList(text)) out.push_back(parseUint(t, flag));
  if (out.empty()) throw Error(flag + ": expected a comma-separated list of integers");
  return out;
}

std::vector<std::string> parseStringList(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(text);
  while (std::getline(in, cur, ','))
    if (!cur.empty()) out.push_back(cur);
  return out;
}

OffsetMode parseOffset(const std::string& text, const std::string& flag) {
  if (text == "bias") return OffsetMode::Bias;
  if (text == "robust") return OffsetMode::Robust;
  throw Error(flag + ": expected offset mode 'bias' or 'robust', got '" + text + "'");
}

const char* offsetName(OffsetMode mode) { return mode == OffsetMode::Robust ? "robust" : "bias"; }

void checkDepths(const std::vector<std::uint32_t>& depths, const std::string& where) {
  for (std::uint32_t d : depths) {
    RenderSettings s;
    s.maxDepth = d;
    checked(s, where);
  }
}

void checkSpps(const std::vector<std::uint32_t>& spps, const std::string& where) {
  for (std::uint32_t v : spps) {
    RenderSettings s;
    s.spp = v;
    checked(s, where);
  }
}

void checkThreadCounts(const std::vector<std::uint32_t>& threads, const std::string& where) {
  for (std::uint32_t t : threads)
    if (t > kMaxThreads)
      throw Error(where + ": thread count " + std::to_string(t) + " out of range [0, " + std::to_string(kMaxThreads) +
                  "] (0: all cores)");
}

void checkBias(double bias, const std::string& where) {
  // Checked as a double: 1e39 would become float infinity before the CLIs' check saw it.
  if (!(std::isfinite(bias) && bias >= 0 && bias < 1e6))
    throw Error(where + ": bias must be a finite non-negative number below 1e6");
}

void checkSweepValues(const Sweep& s, const std::string& prefix) {
  checkDepths(s.depths, prefix + "depths");
  checkSpps(s.spp, prefix + "spp");
  checkThreadCounts(s.threads, prefix + "threads");
  checkBias(s.bias, prefix + "bias");
  // 0 is "derived from the sweep" for both.
  if (s.reference.spp) checkSpps({s.reference.spp}, prefix + "reference.spp");
  checkDepths({s.reference.maxDepth}, prefix + "reference.depth");
}

RenderSettings referenceSettings(const Sweep& sweep, std::uint32_t width, std::uint32_t height) {
  RenderSettings s;
  s.width = width, s.height = height;
  s.spp = sweep.reference.spp ? sweep.reference.spp : 4 * *std::max_element(sweep.spp.begin(), sweep.spp.end());
  s.maxDepth = sweep.reference.maxDepth
                   ? sweep.reference.maxDepth
                   : std::max<std::uint32_t>(32, *std::max_element(sweep.depths.begin(), sweep.depths.end()));
  s.offset = sweep.reference.offset;
  if (sweep.reference.seed && *sweep.reference.seed == sweep.seed)
    throw Error("reference.seed " + std::to_string(sweep.seed) +
                " is the sweep's own seed: the reference would share the samples of the images it grades");
  s.bias = sweep.bias, s.seed = sweep.reference.seed.value_or(referenceSeed(sweep.seed));
  return s;
}

std::uint32_t referenceSeed(std::uint32_t sweepSeed) {
  const std::string h = fnv1aHex("rtbench-reference-seed;" + std::to_string(sweepSeed));
  const auto s = std::uint32_t(std::stoul(h.substr(8), nullptr, 16));
  return s == sweepSeed ? s + 1 : s;
}

std::vector<SweepPoint> expandSweeps(const std::vector<Sweep>& sweeps, const EngineResolver& resolver) {
  std::vector<SweepPoint> points;
  std::set<std::string> seen;
  for (Sweep sw : sweeps) {
    std::sort(sw.depths.begin(), sw.depths.end());
    std::sort(sw.spp.begin(), sw.spp.end());
    std::vector<std::string> engines;
    for (const std::string& spec : sw.engines)
      for (const std::string& e : resolver.expand(spec))
        if (std::find(engines.begin(), engines.end(), e) == engines.end()) engines.push_back(e);
    // Naive first: every other engine's agreement error is measured against its images.
    std::stable_partition(engines.begin(), engines.end(), [](const std::string& e) { return e == "naive"; });
    for (const std::string& scene : sw.scenes)
      for (const std::string& engine : engines)
        for (std::uint32_t t : sw.threads)
          for (const auto& [w, h] : sw.sizes)
            for (OffsetMode off : sw.offsets)
              for (std::uint32_t d : sw.depths)
                for (std::uint32_t spp : sw.spp) {
                  SweepPoint p;
                  p.scene = scene, p.engine = engine, p.width = w, p.height = h, p.spp = spp, p.maxDepth = d;
                  p.offset = off, p.threads = resolver.normalizeThreads(engine, t), p.bias = sw.bias;
                  p.seed = sw.seed;
                  if (sw.reference.enabled) {
                    p.reference = referenceSettings(sw, w, h);
                    p.referenceEngine = sw.reference.engine;
                    p.referenceMinWeight = sw.reference.minWeight;
                  }
                  if (seen.insert(p.key()).second) points.push_back(p);
                }
  }
  // Group by scene, keeping the first-seen order, so each scene is loaded and built once per engine.
  std::vector<std::string> sceneOrder;
  for (const SweepPoint& p : points)
    if (std::find(sceneOrder.begin(), sceneOrder.end(), p.scene) == sceneOrder.end()) sceneOrder.push_back(p.scene);
  std::stable_sort(points.begin(), points.end(), [&](const SweepPoint& a, const SweepPoint& b) {
    auto rank = [&](const SweepPoint& p) {
      return std::pair(std::find(sceneOrder.begin(), sceneOrder.end(), p.scene) - sceneOrder.begin(),
                       p.engine == "naive" ? 0 : 1);
    };
    return rank(a) < rank(b);
  });
  return points;
}

std::string referenceHash(const std::string& scene, const std::string& sceneHash, const std::string& codeVersion,
                          const RenderSettings& s, float minWeight) {
  std::ostringstream o;
  o << "rtbench-reference-v2;scene=" << scene << ";content=" << sceneHash << ";code=" << codeVersion
    << ";size=" << s.width << "x" << s.height << ";spp=" << s.spp << ";depth=" << s.maxDepth
    << ";offset=" << offsetName(s.offset) << ";bias=" << formatFloat(s.bias) << ";seed=" << s.seed;
  if (minWeight > 0) o << ";min_weight=" << formatFloat(minWeight);
  return fnv1aHex(o.str());
}

}  // namespace rtb::bench
