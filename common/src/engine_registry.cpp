#include "rtb/engine_registry.h"

#include <string>

namespace rtb {

const EngineVariant* findEngineVariant(std::string_view spec) {
  for (const EngineVariant& v : kEngineVariants)
    if (v.spec == spec) return &v;
  return nullptr;
}

std::vector<std::string> defaultEngineSet() {
  std::vector<std::string> out;
  for (const EngineVariant& v : kEngineVariants)
    if (v.inAll) out.emplace_back(v.spec);
  return out;
}

bool engineBinaryIsGpu(std::string_view binary) {
  for (const EngineVariant& v : kEngineVariants)
    if (v.binary == binary) return v.gpu;
  return false;
}

std::string engineCommand(std::string_view engineName) {
  // The naive engine names its watertight build by a suffix (naive_engine.cpp), not a spec of its own.
  constexpr std::string_view kWatertight = "-watertight";
  std::string_view spec = engineName;
  const bool watertight =
      spec.size() > kWatertight.size() && spec.substr(spec.size() - kWatertight.size()) == kWatertight;
  if (watertight) spec.remove_suffix(kWatertight.size());
  const EngineVariant* v = findEngineVariant(spec);
  std::string out(v ? v->binary : std::string_view("rt-"));
  if (!v) out.append(spec);
  if (v && !v->binaryArgs.empty()) out.append(" ").append(v->binaryArgs);
  if (watertight) out += " --watertight";
  return out;
}

}  // namespace rtb
