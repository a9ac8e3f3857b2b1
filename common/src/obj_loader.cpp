// Wavefront OBJ, the subset a triangle tracer needs: v, vt, vn and f (polygons fan-triangulated,
// negative indices relative); every object and group merged into one mesh; other statements
// (o, g, s, usemtl, mtllib, l, p, ...) ignored. Our own reader rather than a library's so that every
// number is checked: non-finite values, indices that do not fit, and memory are refused with the
// line that caused them.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string printable(std::string_view t) {
  std::string s(t.substr(0, 32));
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return s;
}

// Splits a line (comment removed) into whitespace-separated words, at most `max` + 1 of them (one
// more than allowed tells the caller the line is too long).
void splitWords(std::string_view line, std::vector<std::string_view>& words, std::size_t max) {
  words.clear();
  std::size_t k = 0;
  while (k < line.size() && words.size() <= max) {
    while (k < line.size() && isBlank(line[k])) ++k;
    const std::size_t b = k;
    while (k < line.size() && !isBlank(line[k])) ++k;
    if (k > b) words.push_back(line.substr(b, k - b));
  }
}

template <class F>
void forEachLine(const std::string& text, const F& f) {
  std::size_t line = 1, b = 0;
  while (b <= text.size()) {
    std::size_t e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    std::string_view l = std::string_view(text).substr(b, e - b);
    if (const std::size_t hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
    f(l, line);
    ++line;
    b = e + 1;
  }
}

struct Ref {
  std::int64_t v = 0, t = -1, n = -1;  // 0-based; -1: absent
};

class Parser {
 public:
  Parser(const std::string& where) : m_where(where) {}
  [[noreturn]] void fail(std::size_t line, const std::string& what) const {
    throw Error(m_where + ":" + std::to_string(line) + ": " + what);
  }
  float number(std::string_view w, std::size_t line, const char* what) const {
    const std::string s(w);
    char* end = nullptr;
    const float v = std::strtof(s.c_str(), &end);
    if (end != s.c_str() + s.size() || s.empty())
      fail(line, std::string("expected ") + what + " (a number), got '" + printable(w) + "'");
    if (!std::isfinite(v)) fail(line, std::string(what) + " must be finite, got '" + printable(w) + "'");
    return v;
  }
  // An OBJ index: 1-based, or negative (relative to the elements read so far).
  std::int64_t index(std::string_view w, std::size_t line, const char* what, const char* plural,
                     std::size_t count) const {
    const std::string s(w);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (end != s.c_str() + s.size() || s.empty() || errno == ERANGE)
      fail(line, std::string(what) + " index '" + printable(w) + "' is not an integer that fits");
    const long long resolved = v > 0 ? v - 1 : v < 0 ? (long long)count + v : -1;
    if (resolved < 0 || resolved >= (long long)count)
      fail(line, std::string(what) + " index " + s + " out of range (" + std::to_string(count) + " " + plural + ")");
    return resolved;
  }

 private:
  std::string m_where;
};

}  // namespace

Mesh parseObj(const std::string& text, const std::string& path, const MemoryBudget& budget) {
  // Pass 1: counts, for the memory estimate before anything is allocated.
  std::uint64_t nv = 0, nt = 0, nn = 0, corners = 0;
  std::vector<std::string_view> w;
  forEachLine(text, [&](std::string_view l, std::size_t) {
    splitWords(l, w, 1025);
    if (w.empty()) return;
    if (w[0] == "v")
      ++nv;
    else if (w[0] == "vt")
      ++nt;
    else if (w[0] == "vn")
      ++nn;
    else if (w[0] == "f" && w.size() > 3)
      corners += 3 * (std::min<std::size_t>(w.size(), 1025) - 3);
  });
  budget.check(nv * 12 + nt * 8 + nn * 12 + corners * (4 + 12 + 8),
               path + " (" + std::to_string(corners / 3) + " triangles)");

  Parser p(path);
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  positions.reserve(nv), normals.reserve(nn), uvs.reserve(nt);
  std::vector<Ref> refs;
  refs.reserve(corners);
  bool allNormals = true, allUvs = true;
  std::vector<Ref> face;
  forEachLine(text, [&](std::string_view l, std::size_t line) {
    splitWords(l, w, 1025);
    const std::size_t n = w.size();
    if (n == 0) return;
    if (w[0] == "v") {
      // x y z, optionally w or a colour r g b
      if (n != 4 && n != 5 && n != 7) p.fail(line, "a vertex needs x y z (and optionally w, or r g b)");
      for (std::size_t k = 4; k < n; ++k) p.number(w[k], line, "vertex attribute");
      positions.push_back(
          {p.number(w[1], line, "vertex x"), p.number(w[2], line, "vertex y"), p.number(w[3], line, "vertex z")});
    } else if (w[0] == "vt") {
      if (n < 2 || n > 4) p.fail(line, "a texture coordinate needs u [v [w]]");
      for (std::size_t k = 3; k < n; ++k) p.number(w[k], line, "texture w");
      uvs.push_back({p.number(w[1], line, "texture u"), n > 2 ? p.number(w[2], line, "texture v") : 0.0f});
    } else if (w[0] == "vn") {
      if (n != 4) p.fail(line, "a normal needs x y z");
      normals.push_back(
          {p.number(w[1], line, "normal x"), p.number(w[2], line, "normal y"), p.number(w[3], line, "normal z")});
    } else if (w[0] == "f") {
      if (n < 4) p.fail(line, "a face needs at least 3 vertices");
      if (n > 1025) p.fail(line, "a face has more than 1024 vertices");
      face.clear();
      for (std::size_t k = 1; k < n; ++k) {
        const std::string_view s = w[k];
        const std::size_t a = s.find('/');
        const std::size_t b = a == std::string_view::npos ? a : s.find('/', a + 1);
        Ref r;
        r.v = p.index(s.substr(0, a), line, "vertex", "vertices", positions.size());
        if (a != std::string_view::npos) {
          const std::string_view t = s.substr(a + 1, b == std::string_view::npos ? std::string_view::npos : b - a - 1);
          if (!t.empty()) r.t = p.index(t, line, "texture coordinate", "texture coordinates", uvs.size());
          if (b != std::string_view::npos) r.n = p.index(s.substr(b + 1), line, "normal", "normals", normals.size());
        }
        allUvs = allUvs && r.t >= 0;
        allNormals = allNormals && r.n >= 0;
        face.push_back(r);
      }
      for (std::size_t k = 1; k + 1 < n - 1; ++k) {  // fan from the face's first vertex
        refs.push_back(face[0]);
        refs.push_back(face[k]);
        refs.push_back(face[k + 1]);
      }
    }
  });
  if (refs.empty()) throw Error(path + ": no faces");
  Mesh m;
  m.name = path;
  m.positions = std::move(positions);
  m.indices.reserve(refs.size());
  for (const Ref& r : refs) m.indices.push_back(std::uint32_t(r.v));
  if (allNormals) {
    m.normals.reserve(refs.size());
    for (const Ref& r : refs) m.normals.push_back(normals[std::size_t(r.n)]);
  } else {
    m.smooth = false;
  }
  if (allUvs) {
    m.uvs.reserve(refs.size());
    for (const Ref& r : refs) m.uvs.push_back(uvs[std::size_t(r.t)]);
  }
  return m;
}

Mesh loadObj(const std::string& path, const MemoryBudget& budget) {
  const std::string text = readTextFile(path, std::uint64_t(4) << 30, budget);
  return parseObj(text, path, budget.minus(text.size()));
}

}  // namespace rtb
