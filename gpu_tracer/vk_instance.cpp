// The Vulkan instance behind rtb::vk::Context and --list-devices (vk_instance.h): validation layer,
// debug messenger, and the skipping of drivers that cannot start.
#include "vk_instance.h"

#include <algorithm>
#include <charconv>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtb/files.h"
#include "vk_context.h"

namespace rtb::vk {
namespace {

std::atomic<std::uint64_t> g_validationMessages{0};

VKAPI_ATTR VkBool32 VKAPI_CALL debugCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                             VkDebugUtilsMessageTypeFlagsEXT,
                                             const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    ++g_validationMessages;
    std::fprintf(stderr, "vulkan validation: %s\n", data && data->pMessage ? data->pMessage : "(no message)");
  }
  return VK_FALSE;
}

constexpr const char* kNoDriver = "no Vulkan driver: vkCreateInstance found no installable client driver (ICD)";

Instance createInstance(bool validation) {
  loadLoader();
  std::uint32_t version = VK_API_VERSION_1_0;
  if (vkEnumerateInstanceVersion) RTB_VK(vkEnumerateInstanceVersion(&version));
  if (version < VK_API_VERSION_1_2)
    throw Error("Vulkan loader is version " + std::to_string(VK_API_VERSION_MAJOR(version)) + "." +
                std::to_string(VK_API_VERSION_MINOR(version)) + "; rt-vulkan needs 1.2 or newer");
  std::vector<const char*> layers, extensions;
  bool syncValidation = false;
  if (validation) {
    std::uint32_t n = 0;
    RTB_VK(vkEnumerateInstanceLayerProperties(&n, nullptr));
    std::vector<VkLayerProperties> props(n);
    RTB_VK(vkEnumerateInstanceLayerProperties(&n, props.data()));
    bool found = false;
    for (const auto& l : props) found |= std::strcmp(l.layerName, "VK_LAYER_KHRONOS_validation") == 0;
    if (!found)
      throw Error(
          "RTB_VALIDATION=1 but VK_LAYER_KHRONOS_validation is not installed "
          "(Debian package vulkan-validationlayers)");
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    // Synchronization validation (hazards between the trace, the clears and the read-backs) is
    // on with the layer, unless RTB_SYNC_VALIDATION=0; it needs the layer's VK_EXT_validation_features.
    const char* sync = std::getenv("RTB_SYNC_VALIDATION");
    if (!(sync && std::strcmp(sync, "0") == 0)) {
      RTB_VK(vkEnumerateInstanceExtensionProperties("VK_LAYER_KHRONOS_validation", &n, nullptr));
      std::vector<VkExtensionProperties> layerExts(n);
      RTB_VK(vkEnumerateInstanceExtensionProperties("VK_LAYER_KHRONOS_validation", &n, layerExts.data()));
      for (const auto& e : layerExts)
        if (std::strcmp(e.extensionName, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME) == 0) syncValidation = true;
      if (syncValidation) extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    }
  }
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "rtbench";
  app.pEngineName = "rtb_vulkan";
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = std::uint32_t(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = std::uint32_t(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkDebugUtilsMessengerCreateInfoEXT dm{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dm.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dm.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  dm.pfnUserCallback = debugCallback;
  if (validation) ci.pNext = &dm;  // also covers vkCreateInstance / vkDestroyInstance themselves
  const VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = enables;
  if (syncValidation) {
    features.pNext = ci.pNext;
    ci.pNext = &features;
  }
  Instance inst;
  const VkResult r = vkCreateInstance(&ci, nullptr, &inst.instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER) throw Error(kNoDriver);
  if (r < 0) throwVkError(r, "vkCreateInstance");
  loadInstanceFunctions(inst.instance);
  if (validation && vkCreateDebugUtilsMessengerEXT)
    RTB_VK(vkCreateDebugUtilsMessengerEXT(inst.instance, &dm, nullptr, &inst.messenger));
  return inst;
}

std::vector<VkPhysicalDevice> physicalDevices(VkInstance instance) {
  std::uint32_t n = 0;
  RTB_VK(vkEnumeratePhysicalDevices(instance, &n, nullptr));
  std::vector<VkPhysicalDevice> pds(n);
  RTB_VK(vkEnumeratePhysicalDevices(instance, &n, pds.data()));
  pds.resize(n);
  return pds;
}

// Points the loader at the given manifests (both variables: VK_DRIVER_FILES wins where set) until
// destruction, then puts the environment back.
class DriverFilesOverride {
 public:
  explicit DriverFilesOverride(const std::string& files) {
    for (std::size_t i = 0; i < 2; ++i) {
      const char* old = std::getenv(kNames[i]);
      m_had[i] = old != nullptr;
      if (old) m_old[i] = old;
      ::setenv(kNames[i], files.c_str(), 1);
    }
  }
  ~DriverFilesOverride() {
    for (std::size_t i = 0; i < 2; ++i) m_had[i] ? ::setenv(kNames[i], m_old[i].c_str(), 1) : ::unsetenv(kNames[i]);
  }

 private:
  static constexpr const char* kNames[2] = {"VK_DRIVER_FILES", "VK_ICD_FILENAMES"};
  bool m_had[2] = {false, false};
  std::string m_old[2];
};

}  // namespace

void destroyInstance(Instance& inst) {
  if (inst.messenger && vkDestroyDebugUtilsMessengerEXT)
    vkDestroyDebugUtilsMessengerEXT(inst.instance, inst.messenger, nullptr);
  if (inst.instance && vkDestroyInstance) vkDestroyInstance(inst.instance, nullptr);
  inst = Instance{};
}

// The driver manifests the loader reads: VK_DRIVER_FILES (or the older VK_ICD_FILENAMES), else the
// JSON files of its standard folders.
std::vector<std::string> driverManifests() {
  auto split = [](const std::string& list) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start <= list.size()) {
      const std::size_t end = std::min(list.find(':', start), list.size());
      if (end > start) out.push_back(list.substr(start, end - start));
      start = end + 1;
    }
    return out;
  };
  const char* files = std::getenv("VK_DRIVER_FILES");
  if (!files || !*files) files = std::getenv("VK_ICD_FILENAMES");
  if (files && *files) return split(files);
  auto env = [](const char* name, const char* fallback) {
    const char* v = std::getenv(name);
    return std::string(v && *v ? v : fallback);
  };
  const char* home = std::getenv("HOME");
  std::vector<std::string> dirs;
  for (const std::string& d : split(env("XDG_CONFIG_DIRS", "/etc/xdg"))) dirs.push_back(d + "/vulkan/icd.d");
  dirs.push_back("/etc/vulkan/icd.d");
  dirs.push_back(env("XDG_DATA_HOME", home ? (std::string(home) + "/.local/share").c_str() : "") + "/vulkan/icd.d");
  for (const std::string& d : split(env("XDG_DATA_DIRS", "/usr/local/share:/usr/share")))
    dirs.push_back(d + "/vulkan/icd.d");
  std::vector<std::string> out;
  for (const std::string& d : dirs) {
    std::error_code ec;
    std::vector<std::string> here;
    for (const auto& e : std::filesystem::directory_iterator(d, ec))
      if (e.path().extension() == ".json") here.push_back(e.path().string());
    std::sort(here.begin(), here.end());
    out.insert(out.end(), here.begin(), here.end());
  }
  return out;
}

// Why a file is not a driver manifest the loader can use ("" when it looks like one): the loader
// 1.3.239 answers a list holding a garbage manifest with VK_ERROR_OUT_OF_HOST_MEMORY for them all.
std::string manifestProblem(const std::string& manifest) {
  std::string text;
  try {
    text = readTextFile(manifest, std::uint64_t(1) << 20);
  } catch (const Error& e) {
    return std::string("not a readable driver manifest: ") + e.what();
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return "not a driver manifest (not valid JSON)";
  if (!j.is_object() || !j.contains("ICD") || !j["ICD"].is_object() || !j["ICD"].contains("library_path") ||
      !j["ICD"]["library_path"].is_string())
    return "not a driver manifest (no \"ICD\": {\"library_path\": ...})";
  return "";
}

// Whether one manifest's driver starts and lists its devices; the reason when it does not.
std::string probeDriver(const std::string& manifest) {
  if (std::string why = manifestProblem(manifest); !why.empty()) return why;
  DriverFilesOverride only(manifest);
  Instance inst{};
  try {
    inst = createInstance(false);
    physicalDevices(inst.instance);
  } catch (const Error& e) {
    destroyInstance(inst);
    return std::strcmp(e.what(), kNoDriver) == 0 ? "the loader could not load it" : e.what();
  }
  destroyInstance(inst);
  return "";
}

// An instance and its physical devices, drivers that cannot start left out (vk_context.h); the
// manifests left out and why go to `skipped`. A machine with no driver at all keeps kNoDriver.
Instance openInstance(bool validation, std::vector<VkPhysicalDevice>& devices, std::vector<std::string>& skipped) {
  // No loader, no driver at all, a missing validation layer: nothing to skip, the error stands. A
  // vkCreateInstance that fails otherwise, or finds no driver among several manifests, may be one bad
  // manifest spoiling the list: the drivers are tried one by one.
  loadLoader();
  Instance inst{};
  try {
    inst = createInstance(validation);
    devices = physicalDevices(inst.instance);
    return inst;
  } catch (const Error& e) {
    const bool created = inst.instance != VK_NULL_HANDLE;
    destroyInstance(inst);
    const std::size_t manifests = driverManifests().size();
    const bool noDriver = std::strcmp(e.what(), kNoDriver) == 0;
    const bool inCreate = std::strstr(e.what(), "vkCreateInstance") != nullptr;
    if (manifests == 0 || (!created && !inCreate) || (noDriver && manifests < 2)) throw;
  }
  std::vector<std::string> working;
  for (const std::string& m : driverManifests()) {
    const std::string why = probeDriver(m);
    if (why.empty())
      working.push_back(m);
    else
      skipped.push_back(m + ": " + why);
  }
  if (working.empty()) {
    std::string all;
    for (const std::string& s : skipped) all += (all.empty() ? "" : "; ") + s;
    throw Error("no Vulkan driver could start: " + all);
  }
  std::string files;
  for (const std::string& m : working) files += (files.empty() ? "" : ":") + m;
  DriverFilesOverride subset(files);
  inst = createInstance(validation);
  try {
    devices = physicalDevices(inst.instance);
  } catch (...) {
    destroyInstance(inst);
    throw;
  }
  return inst;
}

std::uint64_t deviceLostFault() {
  const char* fault = std::getenv("RTB_VK_FAULT");
  if (!fault || !*fault || std::strcmp(fault, "no-subgroup-arithmetic") == 0) return 0;
  const std::string v = fault;
  if (v.rfind("device-lost:", 0) == 0) {
    std::uint64_t n = 0;
    const char* end = v.data() + v.size();
    const auto r = std::from_chars(v.data() + 12, end, n);
    if (r.ec == std::errc() && r.ptr == end && n >= 1) return n;
  }
  throw Error("RTB_VK_FAULT=" + v + ": expected device-lost:N (N >= 1: the submit to lose) or no-subgroup-arithmetic");
}

std::uint64_t validationMessageCount() { return g_validationMessages.load(); }

bool validationRequested() {
  const char* v = std::getenv("RTB_VALIDATION");
  return v && *v && std::strcmp(v, "0") != 0;
}

}  // namespace rtb::vk
