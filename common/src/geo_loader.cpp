// Scratchapixel's .geo polygon-mesh format (see rtb/scene_loaders.h), read defensively: every count
// is checked against the number of tokens the file actually holds, and the memory it implies against
// the budget, before memory is reserved. Tokens are read one at a time (never stored), and anything
// after the mesh is an error.
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "rtb/error.h"
#include "rtb/files.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// A token for a message: at most 32 bytes, non-printable bytes (a NUL, binary data) as '?'.
std::string printable(std::string_view t) {
  std::string s(t.substr(0, 32));
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return s;
}

class Tokens {
 public:
  Tokens(const std::string& text, const std::string& where) : m_text(text), m_where(where) {
    // One counting pass, so counts in the header can be checked against what the file holds.
    bool in = false;
    for (char c : text) {
      const bool sp = isSpace(c);
      if (!sp && !in) ++m_total;
      in = !sp;
    }
    advance();
  }
  std::size_t remaining() const { return m_total - m_used; }
  [[noreturn]] void fail(const std::string& what) const {
    if (m_used < m_total)
      throw Error(m_where + ":" + std::to_string(m_line) + ": " + what + ", got '" + printable(m_cur) + "'");
    throw Error(m_where + ": unexpected end of file: " + what);
  }
  long long integer(const std::string& what) {
    if (m_used >= m_total) fail("expected " + what);
    const std::string s(m_cur);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    // The whole token must be the number: a NUL inside it would otherwise end the parse early.
    if (end != s.c_str() + s.size() || s.empty() || errno == ERANGE) fail("expected " + what + " (an integer)");
    next();
    return v;
  }
  float real(const std::string& what) {
    if (m_used >= m_total) fail("expected " + what);
    const std::string s(m_cur);
    char* end = nullptr;
    const float v = std::strtof(s.c_str(), &end);
    if (end != s.c_str() + s.size() || s.empty()) fail("expected " + what + " (a number)");
    if (!std::isfinite(v)) fail(what + " must be finite");
    next();
    return v;
  }

 private:
  void next() {
    ++m_used;
    advance();
  }
  // Moves to the next token (m_cur), counting lines on the way.
  void advance() {
    while (m_at < m_text.size() && isSpace(m_text[m_at])) m_line += m_text[m_at++] == '\n';
    const std::size_t b = m_at;
    while (m_at < m_text.size() && !isSpace(m_text[m_at])) ++m_at;
    m_cur = std::string_view(m_text).substr(b, m_at - b);
  }
  const std::string& m_text;
  std::string m_where;
  std::size_t m_total = 0, m_used = 0, m_at = 0, m_line = 1;
  std::string_view m_cur;
};

}  // namespace

Mesh parseGeo(const std::string& text, const std::string& where, const MemoryBudget& budget) {
  Tokens in(text, where);
  const long long faces = in.integer("face count");
  if (faces <= 0) throw Error(where + ": face count must be positive, got " + std::to_string(faces));
  if (std::size_t(faces) > in.remaining())
    throw Error(where + ": face count " + std::to_string(faces) + " exceeds what the file holds");
  const std::string what = where + " (" + std::to_string(faces) + " faces)";
  budget.check(std::uint64_t(faces) * 4, what);
  std::vector<std::uint32_t> faceSize(static_cast<std::size_t>(faces));
  std::size_t faceVerts = 0, triangles = 0;
  for (auto& n : faceSize) {
    long long v = in.integer("vertex count of a face");
    if (v < 3 || v > 1024) in.fail("a face needs 3 to 1024 vertices");
    n = std::uint32_t(v);
    faceVerts += n;
    triangles += n - 2;
  }
  if (faceVerts > in.remaining())
    throw Error(where + ": " + std::to_string(faceVerts) + " vertex indices announced but the file is shorter");
  // Index, normal and st per face-vertex while parsing; then per triangle corner in the mesh.
  budget.check(std::uint64_t(faces) * 4 + std::uint64_t(faceVerts) * 24 + std::uint64_t(triangles) * 72, what);
  std::vector<std::uint32_t> idx(faceVerts);
  long long maxIndex = -1;
  for (auto& i : idx) {
    long long v = in.integer("vertex index");
    if (v < 0 || v > 0x7fffffff) in.fail("vertex index out of range");
    i = std::uint32_t(v);
    maxIndex = std::max(maxIndex, v);
  }
  const std::size_t vertices = std::size_t(maxIndex) + 1;
  // positions (3 each), normals (3 per face-vertex), st (2 per face-vertex)
  const std::size_t need = vertices * 3 + faceVerts * 5;
  if (need > in.remaining())
    throw Error(where + ": file too short: " + std::to_string(vertices) + " vertices (max index " +
                std::to_string(maxIndex) + ") and " + std::to_string(faceVerts) + " face-vertex normals and st need " +
                std::to_string(need) + " numbers, " + std::to_string(in.remaining()) + " remain");
  if (need < in.remaining())
    throw Error(where + ": " + std::to_string(in.remaining() - need) + " tokens after the mesh's " +
                std::to_string(need) + " numbers (trailing data is refused)");
  budget.check(std::uint64_t(faces) * 4 + std::uint64_t(faceVerts) * 24 + std::uint64_t(triangles) * 72 +
                   std::uint64_t(vertices) * 12,
               what);
  std::vector<glm::vec3> pos(vertices), nrm(faceVerts);
  std::vector<glm::vec2> st(faceVerts);
  for (auto& p : pos) p = {in.real("vertex x"), in.real("vertex y"), in.real("vertex z")};
  for (auto& n : nrm) n = {in.real("normal x"), in.real("normal y"), in.real("normal z")};
  for (auto& t : st) t = {in.real("st u"), in.real("st v")};

  Mesh m;
  m.name = where;
  m.positions = std::move(pos);
  m.indices.reserve(triangles * 3), m.normals.reserve(triangles * 3), m.uvs.reserve(triangles * 3);
  std::size_t base = 0;
  for (std::uint32_t n : faceSize) {
    for (std::uint32_t k = 1; k + 1 < n; ++k) {  // fan from the face's first vertex
      for (std::size_t c : {base, base + k, base + k + 1}) {
        m.indices.push_back(idx[c]);
        m.normals.push_back(nrm[c]);
        m.uvs.push_back(st[c]);
      }
    }
    base += n;
  }
  return m;
}

Mesh loadGeo(const std::string& path, const MemoryBudget& budget) {
  // The text is held while parsing: it counts against the budget too.
  const std::string text = readTextFile(path, std::uint64_t(4) << 30, budget);
  return parseGeo(text, path, budget.minus(text.size()));
}

}  // namespace rtb
