#include "rtb/ray_record.h"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "rtb/engine_registry.h"
#include "rtb/error.h"
#include "rtb/render.h"

namespace rtb {
namespace {

// Shortest text that reads back as the same value; JSON has no NaN or infinity, so those are null.
void appendNumber(std::string& s, double v, bool asFloat) {
  if (!std::isfinite(v)) {
    s += "null";
    return;
  }
  char buf[40];
  const auto r = asFloat ? std::to_chars(buf, buf + sizeof buf, float(v)) : std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

void appendVec(std::string& s, const glm::dvec3& v, bool asFloat) {
  s += '[';
  for (int c = 0; c < 3; ++c) {
    if (c) s += ',';
    appendNumber(s, v[c], asFloat);
  }
  s += ']';
}

std::string numberText(double v) {
  std::string s;
  appendNumber(s, v, false);
  return s;
}

}  // namespace

const char* rayKindName(RayKind kind) { return kRayKinds[std::uint32_t(kind) & 3u].name; }

void linkRayTree(std::vector<RayRecord>& rays) {
  std::vector<std::uint32_t> lastAtDepth;  // index of the latest non-shadow ray at each depth
  std::uint32_t index = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    RayRecord& r = rays[i];
    if (i == 0 || r.sample != rays[i - 1].sample) index = 0, lastAtDepth.clear();
    r.index = index++;
    r.parent.reset();
    const bool shadow = r.kind == RayKind::Shadow;
    if (shadow || r.depth > 0) {
      const std::uint32_t d = shadow ? r.depth : r.depth - 1;
      if (d < lastAtDepth.size()) r.parent = lastAtDepth[d];
    }
    if (!shadow) {
      if (lastAtDepth.size() <= r.depth) lastAtDepth.resize(r.depth + 1);
      lastAtDepth[r.depth] = r.index;
    }
  }
}

std::string rayRecordJson(const RayRecord& r, bool f) {
  std::string s = "{\"sample\":" + std::to_string(r.sample) + ",\"ray\":" + std::to_string(r.index) +
                  ",\"parent\":" + (r.parent ? std::to_string(*r.parent) : "null") + ",\"kind\":\"" +
                  rayKindName(r.kind) + "\",\"depth\":" + std::to_string(r.depth) + ",\"origin\":";
  appendVec(s, r.origin, f);
  s += ",\"direction\":";
  appendVec(s, r.direction, f);
  s += ",\"t\":";
  if (r.t)
    appendNumber(s, *r.t, f);
  else
    s += "null";
  s += ",\"triangle\":" + (r.triangle ? std::to_string(*r.triangle) : std::string("null"));
  s += ",\"b1\":";
  if (r.triangle)
    appendNumber(s, r.b1, f);
  else
    s += "null";
  s += ",\"b2\":";
  if (r.triangle)
    appendNumber(s, r.b2, f);
  else
    s += "null";
  if (r.kind == RayKind::Shadow) s += std::string(",\"occluded\":") + (r.occluded ? "true" : "false");
  s += ",\"weight\":";
  appendVec(s, r.weight, f);
  s += ",\"contribution\":";
  appendVec(s, r.contribution, f);
  s += "}";
  return s;
}

std::string rayTreeJsonLines(const std::vector<RayRecord>& rays, bool floatValues) {
  std::string out;
  for (const RayRecord& r : rays) out += rayRecordJson(r, floatValues) + "\n";
  return out;
}

std::vector<RayRecord> parseRayTree(const std::string& text, const std::string& name) {
  std::vector<RayRecord> rays;
  std::istringstream in(text);
  std::string line;
  for (std::size_t lineNo = 1; std::getline(in, line); ++lineNo) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = name + ":" + std::to_string(lineNo) + ": ";
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw Error(where + "not a JSON object (expected one ray per line)");
    auto field = [&](const char* key) -> const nlohmann::json& {
      if (!j.contains(key)) throw Error(where + "missing \"" + key + "\"");
      return j[key];
    };
    auto uint = [&](const char* key) {
      const nlohmann::json& v = field(key);
      if (!v.is_number_unsigned() || v.get<std::uint64_t>() > 0xffffffffu)
        throw Error(where + "\"" + key + "\" must be an unsigned 32-bit integer");
      return v.get<std::uint32_t>();
    };
    auto number = [&](const nlohmann::json& v, const char* key) {
      if (v.is_null()) return double(NAN);
      if (!v.is_number()) throw Error(where + "\"" + key + "\" must be a number or null");
      return v.get<double>();
    };
    auto vec = [&](const char* key) {
      const nlohmann::json& v = field(key);
      if (!v.is_array() || v.size() != 3) throw Error(where + "\"" + key + "\" must be an array of 3 numbers");
      return glm::dvec3(number(v[0], key), number(v[1], key), number(v[2], key));
    };
    RayRecord r;
    r.sample = uint("sample");
    r.index = uint("ray");
    if (!field("parent").is_null()) r.parent = uint("parent");
    const nlohmann::json& kind = field("kind");
    const auto k = std::find_if(std::begin(kRayKinds), std::end(kRayKinds), [&](const RayKindInfo& i) {
      return kind.is_string() && kind.get<std::string>() == i.name;
    });
    if (k == std::end(kRayKinds)) throw Error(where + "\"kind\" must be primary, reflection, refraction or shadow");
    r.kind = k->kind;
    r.depth = uint("depth");
    r.origin = vec("origin");
    r.direction = vec("direction");
    if (!field("t").is_null()) r.t = number(field("t"), "t");
    if (!field("triangle").is_null()) {
      r.triangle = uint("triangle");
      r.b1 = number(field("b1"), "b1");
      r.b2 = number(field("b2"), "b2");
    }
    if (r.kind == RayKind::Shadow) {
      if (!field("occluded").is_boolean()) throw Error(where + "\"occluded\" must be true or false");
      r.occluded = field("occluded").get<bool>();
    }
    r.weight = vec("weight");
    r.contribution = vec("contribution");
    rays.push_back(r);
  }
  return rays;
}

RayTreeDiff compareRayTrees(const std::vector<RayRecord>& a, const std::vector<RayRecord>& b, double tolerance) {
  RayTreeDiff d;
  d.countA = a.size(), d.countB = b.size();
  auto differ = [&](std::size_t i, const std::string& field, std::string va, std::string vb, double diff = 0) {
    d.same = false, d.ray = i, d.field = field, d.a = std::move(va), d.b = std::move(vb), d.difference = diff;
  };
  auto optText = [](const auto& o) { return o ? std::to_string(*o) : std::string("null"); };
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    const RayRecord &x = a[i], &y = b[i];
    if (x.sample != y.sample) return differ(i, "sample", std::to_string(x.sample), std::to_string(y.sample)), d;
    if (x.kind != y.kind) return differ(i, "kind", rayKindName(x.kind), rayKindName(y.kind)), d;
    if (x.depth != y.depth) return differ(i, "depth", std::to_string(x.depth), std::to_string(y.depth)), d;
    if (x.parent != y.parent) return differ(i, "parent", optText(x.parent), optText(y.parent)), d;
    if (x.triangle != y.triangle) return differ(i, "triangle", optText(x.triangle), optText(y.triangle)), d;
    if (x.occluded != y.occluded)
      return differ(i, "occluded", x.occluded ? "true" : "false", y.occluded ? "true" : "false"), d;
    if (x.t.has_value() != y.t.has_value())
      return differ(i, "t", x.t ? numberText(*x.t) : "null", y.t ? numberText(*y.t) : "null"), d;
    std::vector<std::pair<std::string, std::pair<double, double>>> floats;
    auto addVec = [&](const char* name, const glm::dvec3& u, const glm::dvec3& v) {
      for (int c = 0; c < 3; ++c) floats.push_back({std::string(name) + "[" + std::to_string(c) + "]", {u[c], v[c]}});
    };
    addVec("origin", x.origin, y.origin);
    addVec("direction", x.direction, y.direction);
    if (x.t) floats.push_back({"t", {*x.t, *y.t}});
    if (x.triangle) floats.push_back({"b1", {x.b1, y.b1}}), floats.push_back({"b2", {x.b2, y.b2}});
    addVec("weight", x.weight, y.weight);
    addVec("contribution", x.contribution, y.contribution);
    double worst = 0;
    for (const auto& [name, v] : floats) {
      const double diff = std::abs(v.first - v.second);
      const bool bothNan = std::isnan(v.first) && std::isnan(v.second);
      const double rel = bothNan ? 0 : diff / std::max({1.0, std::abs(v.first), std::abs(v.second)});
      if (!bothNan && !(rel <= tolerance)) return differ(i, name, numberText(v.first), numberText(v.second), diff), d;
      worst = std::max(worst, rel);
    }
    d.maxMatched = std::max(d.maxMatched, worst);
  }
  if (a.size() != b.size()) {
    const std::size_t i = std::min(a.size(), b.size());
    differ(i, "count", std::to_string(a.size()), std::to_string(b.size()));
  }
  return d;
}

std::string describeRayTreeDiff(const RayTreeDiff& d, const std::vector<RayRecord>& a) {
  std::ostringstream s;
  s.precision(9);
  if (d.same) {
    s << "same ray tree: " << d.countA << " rays; largest relative float difference " << d.maxMatched;
    return s.str();
  }
  s << "first difference at ray " << d.ray;
  if (d.ray < a.size()) {
    const RayRecord& r = a[d.ray];
    s << " (sample " << r.sample << ", ray " << r.index << ", " << rayKindName(r.kind) << ", depth " << r.depth
      << ", parent " << (r.parent ? std::to_string(*r.parent) : "none") << ")";
  }
  if (d.field == "count")
    s << ": A has " << d.countA << " rays, B " << d.countB;
  else
    s << ": " << d.field << " " << d.a << " vs " << d.b;
  if (d.difference > 0) s << " (|difference| " << d.difference << ")";
  s << "; the " << d.ray << " rays before it agree within a relative " << d.maxMatched;
  return s.str();
}

std::uint64_t CostImage::totalRays() const {
  std::uint64_t sum = 0;
  for (std::uint64_t r : rays) sum += r;
  return sum;
}

namespace {
std::atomic<std::uint64_t> g_rayRecordLimit{0};
}  // namespace

void setRayRecordLimit(std::uint64_t records) { g_rayRecordLimit = records; }
std::uint64_t rayRecordLimit() { return g_rayRecordLimit; }

void rayRecordLimitExceeded(std::uint64_t limit) {
  throw Error("--trace-pixel: the ray tree passed " + std::to_string(limit) + " rays (about " +
              std::to_string((limit * kRayRecordBytes) >> 20) +
              " MiB with its JSON), more than the memory allowed (--max-memory, or the memory available) lets it "
              "hold; trace one sample (X,Y,SAMPLE), or lower --depth, or raise --min-weight");
}

Image costImageToImage(const CostImage& cost) {
  RTB_CHECK(cost.rays.size() == std::size_t(cost.width) * cost.height);
  Image img(cost.width, cost.height);
  for (std::size_t p = 0; p < cost.rays.size(); ++p) {
    // float holds integers exactly only to 2^24: B keeps what R rounded away (an integer below 2^24,
    // exact), so R + B is the count up to 2^48, and B is 0 wherever R alone is exact.
    const float r = float(cost.rays[p]);
    img.rgb[3 * p] = r;
    img.rgb[3 * p + 1] = cost.seconds.empty() ? 0.0f : cost.seconds[p] * 1e6f;
    img.rgb[3 * p + 2] = float(double(cost.rays[p]) - double(r));
  }
  return img;
}

PixelSample parsePixelSample(const std::string& text, const std::string& flag) {
  std::vector<std::uint32_t> v;
  const char* p = text.data();
  const char* end = text.data() + text.size();
  bool dangling = false;  // a comma with no number after it ("1,2,")
  while (true) {
    std::uint32_t n = 0;
    const auto r = std::from_chars(p, end, n);
    if (r.ec != std::errc() || v.size() == 3) break;
    v.push_back(n);
    dangling = false;
    p = r.ptr;
    if (p == end || *p != ',') break;
    ++p;
    dangling = true;
  }
  if (p != end || dangling || v.size() < 2 || v.size() > 3)
    throw Error(flag + " " + text + ": expected X,Y or X,Y,SAMPLE (unsigned integers, e.g. 80,58 or 80,58,0)");
  PixelSample ps{v[0], v[1], std::nullopt};
  if (v.size() == 3) ps.sample = v[2];
  return ps;
}

void checkPixelSample(const PixelSample& p, const RenderSettings& s, const std::string& flag) {
  if (p.x >= s.width || p.y >= s.height)
    throw Error(flag + ": pixel (" + std::to_string(p.x) + ", " + std::to_string(p.y) + ") is outside the " +
                std::to_string(s.width) + "x" + std::to_string(s.height) + " image");
  if (p.sample && *p.sample >= s.spp)
    throw Error(flag + ": sample " + std::to_string(*p.sample) + " out of range: the render has spp " +
                std::to_string(s.spp) + " (samples 0 to " + std::to_string(s.spp - 1) + ")");
}

namespace {
// A word as the shell reads it back: as is when it holds only safe characters, else in single quotes.
std::string shellWord(const std::string& w) {
  const bool safe = !w.empty() && w.find_first_not_of(
                                      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                      "_@%+=:,./-") == std::string::npos;
  if (safe) return w;
  std::string q = "'";
  for (char c : w) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

std::string tracePixelCommand(const std::string& engine, const std::string& sceneSpec, const RenderSettings& s,
                              std::uint32_t x, std::uint32_t y, const std::string& out, float minWeight) {
  const std::string program = engineCommand(engine);
  std::string bias, weight;
  appendNumber(bias, s.bias, true);
  appendNumber(weight, minWeight, true);
  return program + " --scene " + shellWord(sceneSpec) + " --width " + std::to_string(s.width) + " --height " +
         std::to_string(s.height) + " --spp " + std::to_string(s.spp) + " --depth " + std::to_string(s.maxDepth) +
         " --bias " + bias + " --seed " + std::to_string(s.seed) + " --offset " +
         (s.offset == OffsetMode::Robust ? "robust" : "bias") + (minWeight > 0 ? " --min-weight " + weight : "") +
         " --trace-pixel " + std::to_string(x) + "," + std::to_string(y) + " > " + shellWord(out);
}

}  // namespace rtb
