// Scratchapixel's .geo polygon-mesh format (see rtb/scene_loaders.h), read defensively: every count
// is checked against the number of tokens the file actually holds before memory is reserved.
#include <cmath>
#include <fstream>
#include <sstream>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

class Tokens {
 public:
  Tokens(const std::string& text, const std::string& where) : m_where(where) {
    std::size_t line = 1, k = 0;
    while (k < text.size()) {
      char c = text[k];
      if (c == '\n') ++line;
      if (std::isspace(static_cast<unsigned char>(c))) {
        ++k;
        continue;
      }
      std::size_t b = k;
      while (k < text.size() && !std::isspace(static_cast<unsigned char>(text[k]))) ++k;
      m_tok.push_back({std::string_view(text).substr(b, k - b), line});
    }
    m_text = &text;
  }
  std::size_t remaining() const { return m_tok.size() - m_pos; }
  [[noreturn]] void fail(const std::string& what) const {
    if (m_pos < m_tok.size())
      throw Error(m_where + ":" + std::to_string(m_tok[m_pos].line) + ": " + what + ", got '" +
                  std::string(m_tok[m_pos].text.substr(0, 32)) + "'");
    throw Error(m_where + ": unexpected end of file: " + what);
  }
  long long integer(const std::string& what) {
    if (m_pos >= m_tok.size()) fail("expected " + what);
    const std::string s(m_tok[m_pos].text);
    char* end = nullptr;
    errno = 0;
    long long v = std::strtoll(s.c_str(), &end, 10);
    if (*end != '\0' || errno == ERANGE) fail("expected " + what + " (an integer)");
    ++m_pos;
    return v;
  }
  float real(const std::string& what) {
    if (m_pos >= m_tok.size()) fail("expected " + what);
    const std::string s(m_tok[m_pos].text);
    char* end = nullptr;
    float v = std::strtof(s.c_str(), &end);
    if (*end != '\0' || s.empty()) fail("expected " + what + " (a number)");
    if (!std::isfinite(v)) fail(what + " must be finite");
    ++m_pos;
    return v;
  }

 private:
  struct Tok {
    std::string_view text;
    std::size_t line;
  };
  std::vector<Tok> m_tok;
  std::size_t m_pos = 0;
  std::string m_where;
  const std::string* m_text = nullptr;
};

}  // namespace

Mesh parseGeo(const std::string& text, const std::string& where) {
  Tokens in(text, where);
  const long long faces = in.integer("face count");
  if (faces <= 0) throw Error(where + ": face count must be positive, got " + std::to_string(faces));
  if (std::size_t(faces) > in.remaining())
    throw Error(where + ": face count " + std::to_string(faces) + " exceeds what the file holds");
  std::vector<std::uint32_t> faceSize(static_cast<std::size_t>(faces));
  std::size_t faceVerts = 0;
  for (auto& n : faceSize) {
    long long v = in.integer("vertex count of a face");
    if (v < 3 || v > 1024) in.fail("a face needs 3 to 1024 vertices");
    n = std::uint32_t(v);
    faceVerts += n;
  }
  if (faceVerts > in.remaining())
    throw Error(where + ": " + std::to_string(faceVerts) + " vertex indices announced but the file is shorter");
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
                std::to_string(maxIndex) + ") and " + std::to_string(faceVerts) +
                " face-vertex normals and st need " + std::to_string(need) + " numbers, " +
                std::to_string(in.remaining()) + " remain");
  std::vector<glm::vec3> pos(vertices), nrm(faceVerts);
  std::vector<glm::vec2> st(faceVerts);
  for (auto& p : pos) p = {in.real("vertex x"), in.real("vertex y"), in.real("vertex z")};
  for (auto& n : nrm) n = {in.real("normal x"), in.real("normal y"), in.real("normal z")};
  for (auto& t : st) t = {in.real("st u"), in.real("st v")};

  Mesh m;
  m.name = where;
  m.positions = std::move(pos);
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

std::string readTextFile(const std::string& path, std::size_t maxBytes) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open file");
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw Error(path + ": cannot read file");
  if (std::size_t(size) > maxBytes)
    throw Error(path + ": file is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(maxBytes));
  f.seekg(0);
  std::string text(std::size_t(size), '\0');
  f.read(text.data(), size);
  if (!f) throw Error(path + ": read failed");
  return text;
}

Mesh loadGeo(const std::string& path) { return parseGeo(readTextFile(path, std::size_t(4) << 30), path); }

}  // namespace rtb
