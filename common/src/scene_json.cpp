// The JSON scene format (schema in docs/cli.md, "Scene files") and loadScene().
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"
#include "rtb/strict_json.h"

namespace rtb {

namespace {

using nlohmann::json;

class Reader {
 public:
  explicit Reader(std::string where) : m_where(std::move(where)) {}
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw Error(m_where + ": " + path + ": " + what);
  }
  double number(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected a number");
    double v = j.get<double>();
    if (!std::isfinite(v)) fail(path, "must be finite");
    return v;
  }
  std::uint32_t count(const json& j, const std::string& path, std::uint32_t lo, std::uint32_t hi) const {
    if (!j.is_number_integer()) fail(path, "expected an integer");
    long long v = j.get<long long>();
    if (v < lo || v > hi)
      fail(path, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
    return std::uint32_t(v);
  }
  glm::vec3 vec3(const json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3) fail(path, "expected an array of 3 numbers");
    return {float(number(j[0], path + "[0]")), float(number(j[1], path + "[1]")), float(number(j[2], path + "[2]"))};
  }
  // 16 numbers in the lesson's row-vector convention (v' = v*M, translation in the last row);
  // read column by column into GLM, that is transposed into our column-vector convention.
  glm::mat4 matrix(const json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 16) fail(path, "expected an array of 16 numbers (row-vector convention)");
    float a[16];
    for (int k = 0; k < 16; ++k) a[k] = float(number(j[k], path + "[" + std::to_string(k) + "]"));
    return glm::make_mat4(a);
  }
  std::string string(const json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "expected a string");
    return j.get<std::string>();
  }
  bool boolean(const json& j, const std::string& path) const {
    if (!j.is_boolean()) fail(path, "expected true or false");
    return j.get<bool>();
  }
  void onlyKeys(const json& j, const std::string& path, std::initializer_list<const char*> keys) const {
    if (!j.is_object()) fail(path, "expected an object");
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool known = false;
      for (const char* k : keys) known = known || it.key() == k;
      if (!known) fail(path, "unknown key '" + it.key() + "'");
    }
  }

 private:
  std::string m_where;
};

Material readMaterial(const Reader& r, const std::string& name, const json& j, const std::string& path) {
  r.onlyKeys(j, path, {"type", "albedo", "tint", "pattern", "ior", "eta", "k", "casts_shadow"});
  Material m;
  m.name = name;
  const std::string type = j.contains("type") ? r.string(j["type"], path + ".type") : "diffuse";
  if (type == "diffuse") {
    m.type = MaterialType::Diffuse;
    if (j.contains("albedo")) m.albedo = r.vec3(j["albedo"], path + ".albedo");
    if (j.contains("pattern")) {
      const json& p = j["pattern"];
      r.onlyKeys(p, path + ".pattern", {"type", "angle", "scale"});
      const std::string pt = p.contains("type") ? r.string(p["type"], path + ".pattern.type") : "stripes";
      if (pt == "stripes") {
        m.pattern = Pattern::Stripes;
        if (p.contains("angle")) m.stripeAngleDeg = float(r.number(p["angle"], path + ".pattern.angle"));
        if (p.contains("scale")) m.stripeScale = float(r.number(p["scale"], path + ".pattern.scale"));
      } else if (pt != "none") {
        r.fail(path + ".pattern.type", "expected 'stripes' or 'none', got '" + pt + "'");
      }
    }
  } else if (type == "mirror") {
    m.type = MaterialType::Mirror;
    m.albedo = j.contains("tint") ? r.vec3(j["tint"], path + ".tint") : glm::vec3(1);
  } else if (type == "dielectric") {
    m.type = MaterialType::Dielectric;
    m.castsShadow = false;
    m.albedo = glm::vec3(1);
    if (j.contains("ior")) m.ior = float(r.number(j["ior"], path + ".ior"));
    if (!(m.ior > 0)) r.fail(path + ".ior", "must be positive");
  } else if (type == "conductor") {
    m.type = MaterialType::Conductor;
    m.albedo = glm::vec3(1);
    if (!j.contains("eta") || !j.contains("k")) r.fail(path, "a conductor needs eta and k (RGB)");
    m.eta = r.vec3(j["eta"], path + ".eta");
    m.k = r.vec3(j["k"], path + ".k");
    if (!(m.eta.x > 0 && m.eta.y > 0 && m.eta.z > 0)) r.fail(path + ".eta", "must be positive");
    if (!(m.k.x > 0 && m.k.y > 0 && m.k.z > 0)) r.fail(path + ".k", "must be positive");
  } else {
    r.fail(path + ".type", "expected 'diffuse', 'mirror', 'dielectric' or 'conductor', got '" + type + "'");
  }
  if (j.contains("casts_shadow")) m.castsShadow = r.boolean(j["casts_shadow"], path + ".casts_shadow");
  return m;
}

}  // namespace

namespace {

std::uint64_t meshBytes(const Mesh& m) {
  return m.positions.size() * sizeof(glm::vec3) + m.indices.size() * 4 + m.normals.size() * sizeof(glm::vec3) +
         m.uvs.size() * sizeof(glm::vec2);
}

}  // namespace

Scene parseSceneJson(const std::string& text, const std::string& where, const std::string& baseDir,
                     const MemoryBudget& budget) {
  json doc;
  try {
    doc = parseJsonStrict(text, where);
  } catch (const json::parse_error& e) {
    // nlohmann counts the characters read, the offending one last; a person looks for a line and column.
    const std::size_t at = std::min<std::size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const std::size_t lineStart = at == 0 ? 0 : text.rfind('\n', at - 1) + 1;  // npos + 1 == 0
    const std::size_t line = 1 + std::size_t(std::count(text.begin(), text.begin() + std::ptrdiff_t(at), '\n'));
    throw Error(where + ": invalid JSON at line " + std::to_string(line) + ", column " +
                std::to_string(at - lineStart + 1) + ": " +
                std::string(e.what()).substr(std::string(e.what()).find(':') + 2));
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    const std::string w = e.what();
    throw Error(where + ": invalid JSON: " + w.substr(w.find(']') + 2));
  }
  Reader r(where);
  r.onlyKeys(doc, "scene", {"name", "camera", "background", "materials", "meshes", "lights", "render"});
  Scene s;
  s.name = doc.contains("name") ? r.string(doc["name"], "name") : std::filesystem::path(where).stem().string();

  if (!doc.contains("materials")) r.fail("materials", "missing (an object of named materials)");
  const json& mats = doc["materials"];
  if (!mats.is_object() || mats.empty()) r.fail("materials", "expected a non-empty object of named materials");
  std::map<std::string, std::uint32_t> materialIndex;  // by name: a scene may hold 10^5 materials
  for (auto it = mats.begin(); it != mats.end(); ++it) {
    materialIndex.emplace(it.key(), std::uint32_t(s.materials.size()));
    s.materials.push_back(readMaterial(r, it.key(), it.value(), "materials." + it.key()));
  }

  if (!doc.contains("meshes")) r.fail("meshes", "missing (an array of meshes)");
  const json& meshes = doc["meshes"];
  if (!meshes.is_array() || meshes.empty()) r.fail("meshes", "expected a non-empty array");
  std::uint64_t used = 0;  // by the meshes loaded so far
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const std::string path = "meshes[" + std::to_string(k) + "]";
    const json& jm = meshes[k];
    r.onlyKeys(jm, path, {"file", "material", "transform", "smooth"});
    if (!jm.contains("file")) r.fail(path + ".file", "missing (a .geo or .obj path)");
    const std::string fileName = r.string(jm["file"], path + ".file");
    // A NUL would end the name the system opens before the extension checked here.
    if (fileName.find('\0') != std::string::npos) r.fail(path + ".file", "contains a NUL character");
    std::filesystem::path file = fileName;
    if (file.is_relative()) file = std::filesystem::path(baseDir) / file;
    const std::string ext = file.extension().string();
    Mesh mesh;
    if (ext == ".geo")
      mesh = loadGeo(file.string(), budget.minus(used));
    else if (ext == ".obj")
      mesh = loadObj(file.string(), budget.minus(used));
    else
      r.fail(path + ".file", "expected a .geo or .obj file, got '" + file.string() + "'");
    if (!jm.contains("material")) r.fail(path + ".material", "missing (a name from materials)");
    const std::string mname = r.string(jm["material"], path + ".material");
    const auto found = materialIndex.find(mname);
    if (found == materialIndex.end()) r.fail(path + ".material", "unknown material '" + mname + "'");
    mesh.material = found->second;
    if (jm.contains("transform")) mesh.objectToWorld = r.matrix(jm["transform"], path + ".transform");
    if (jm.contains("smooth")) mesh.smooth = r.boolean(jm["smooth"], path + ".smooth");
    const Material& mat = s.materials[mesh.material];
    if (mat.pattern == Pattern::Stripes && mesh.uvs.empty())
      s.warnings.push_back(path + " (" + file.string() + "): material '" + mname +
                           "' has stripes, but the mesh has no texture coordinates: the stripes read u = v = 0 "
                           "and come out flat (add vt entries to the OBJ)");
    used += meshBytes(mesh);
    s.meshes.push_back(std::move(mesh));
  }

  if (doc.contains("lights")) {
    const json& lights = doc["lights"];
    if (!lights.is_array()) r.fail("lights", "expected an array");
    for (std::size_t k = 0; k < lights.size(); ++k) {
      const std::string path = "lights[" + std::to_string(k) + "]";
      const json& jl = lights[k];
      r.onlyKeys(jl, path, {"type", "direction", "position", "color", "intensity"});
      Light l;
      const std::string type = jl.contains("type") ? r.string(jl["type"], path + ".type") : "distant";
      if (type == "distant") {
        l.type = LightType::Distant;
        if (!jl.contains("direction")) r.fail(path + ".direction", "missing");
        glm::vec3 d = r.vec3(jl["direction"], path + ".direction");
        if (!(glm::length(d) > 0)) r.fail(path + ".direction", "must not be zero");
        l.direction = glm::normalize(d);
      } else if (type == "point") {
        l.type = LightType::Point;
        if (!jl.contains("position")) r.fail(path + ".position", "missing");
        l.position = r.vec3(jl["position"], path + ".position");
      } else {
        r.fail(path + ".type", "expected 'distant' or 'point', got '" + type + "'");
      }
      if (jl.contains("color")) l.color = r.vec3(jl["color"], path + ".color");
      if (jl.contains("intensity")) l.intensity = float(r.number(jl["intensity"], path + ".intensity"));
      if (l.intensity < 0) r.fail(path + ".intensity", "must be non-negative");
      s.lights.push_back(l);
    }
  }

  if (!doc.contains("camera")) r.fail("camera", "missing");
  const json& cam = doc["camera"];
  r.onlyKeys(cam, "camera", {"camera_to_world", "eye", "target", "up", "fov"});
  if (cam.contains("camera_to_world")) {
    s.camera.cameraToWorld = r.matrix(cam["camera_to_world"], "camera.camera_to_world");
  } else if (cam.contains("eye") && cam.contains("target")) {
    glm::vec3 eye = r.vec3(cam["eye"], "camera.eye"), target = r.vec3(cam["target"], "camera.target");
    if (!(glm::length(target - eye) > 0)) r.fail("camera.target", "must differ from camera.eye");
    const glm::vec3 up = cam.contains("up") ? r.vec3(cam["up"], "camera.up") : glm::vec3(0, 1, 0);
    if (!(glm::length(up) > 0)) r.fail("camera.up", "must not be zero");
    // lookAt builds the camera's x axis as cross(view, up): parallel vectors leave it undefined.
    const glm::vec3 view = glm::normalize(target - eye);
    if (!(glm::length(glm::cross(view, glm::normalize(up))) > 1e-6f)) {
      std::ostringstream o;
      o << "the view direction (target - eye = " << (target - eye).x << ", " << (target - eye).y << ", "
        << (target - eye).z << ") is parallel to up (" << up.x << ", " << up.y << ", " << up.z
        << "); give the camera another \"up\", e.g. [0, 0, -1]";
      r.fail(cam.contains("up") ? "camera.up" : "camera", o.str());
    }
    s.camera.cameraToWorld = glm::inverse(glm::lookAt(eye, target, up));
  } else {
    r.fail("camera", "expected camera_to_world, or eye and target");
  }
  if (cam.contains("fov")) s.camera.fovDeg = float(r.number(cam["fov"], "camera.fov"));
  if (doc.contains("background")) s.background = r.vec3(doc["background"], "background");

  if (doc.contains("render")) {
    const json& jr = doc["render"];
    r.onlyKeys(jr, "render", {"width", "height", "spp", "max_depth", "bias", "seed", "offset"});
    RenderSettings& rs = s.settings;
    if (jr.contains("width")) rs.width = r.count(jr["width"], "render.width", 1, 65536);
    if (jr.contains("height")) rs.height = r.count(jr["height"], "render.height", 1, 65536);
    if (jr.contains("spp")) rs.spp = r.count(jr["spp"], "render.spp", 1, 1u << 20);
    if (jr.contains("max_depth")) rs.maxDepth = r.count(jr["max_depth"], "render.max_depth", 0, 1024);
    if (jr.contains("seed")) rs.seed = r.count(jr["seed"], "render.seed", 0, 0xffffffffu);
    if (jr.contains("bias")) {
      rs.bias = float(r.number(jr["bias"], "render.bias"));
      if (rs.bias < 0) r.fail("render.bias", "must be non-negative");
    }
    if (jr.contains("offset")) {
      const std::string o = r.string(jr["offset"], "render.offset");
      if (o == "bias")
        rs.offset = OffsetMode::Bias;
      else if (o == "robust")
        rs.offset = OffsetMode::Robust;
      else
        r.fail("render.offset", "expected 'bias' or 'robust', got '" + o + "'");
    }
  }
  validateScene(s, where);
  return s;
}

Scene loadSceneJson(const std::string& path, const MemoryBudget& budget) {
  const std::string text = readTextFile(path, std::size_t(64) << 20, budget);
  return parseSceneJson(text, path, std::filesystem::path(path).parent_path().string(), budget.minus(text.size()));
}

Scene loadScene(const std::string& spec, const MemoryBudget& budget) {
  if (isBuiltinScene(spec)) return makeBuiltinScene(spec);
  const std::string ext = std::filesystem::path(spec).extension().string();
  if (ext == ".json") return loadSceneJson(spec, budget);
  if (ext == ".geo" || ext == ".obj") {
    // A bare mesh: grey diffuse under a distant light, framed from the front and above.
    Scene s;
    s.name = std::filesystem::path(spec).stem().string();
    s.meshes.push_back(ext == ".geo" ? loadGeo(spec, budget) : loadObj(spec, budget));
    Material m;
    m.name = "default";
    m.albedo = glm::vec3(0.8f);
    s.materials.push_back(m);
    validateScene(s, spec);
    glm::vec3 lo(INFINITY), hi(-INFINITY);
    for (const glm::vec3& p : s.meshes[0].positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    const glm::vec3 c = 0.5f * (lo + hi);
    const float radius = std::max(0.5f * glm::length(hi - lo), 1e-6f);
    const float dist = radius / std::tan(glm::radians(36.87f) / 2) * 1.1f;
    s.camera.cameraToWorld =
        glm::inverse(glm::lookAt(c + glm::normalize(glm::vec3(0, 0.5f, 1)) * dist, c, glm::vec3(0, 1, 0)));
    Light l;
    l.direction = glm::normalize(glm::vec3(0.5f, -1, -0.5f));
    s.lights.push_back(l);
    return s;
  }
  if (!std::filesystem::exists(spec) && spec.find('.') == std::string::npos) return makeBuiltinScene(spec);
  throw Error("scene '" + spec + "': expected a built-in scene name, a .json scene or a .geo/.obj mesh");
}

}  // namespace rtb
