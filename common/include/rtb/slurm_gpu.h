// Which Vulkan device a Slurm task was given. Slurm names a task's GPUs (--gres=gpu:N) in
// SLURM_STEP_GPUS (an srun step) or SLURM_JOB_GPUS (the batch script), as node-wide indices, and
// in CUDA_VISIBLE_DEVICES in the task's own numbering: the node-wide indices when devices are not
// hidden, 0..N-1 when cgroups hide the others (ConstrainDevices=yes, where Vulkan too sees only the
// task's GPUs). Vulkan ignores all three, so the engine maps them to a physical-device index here.
// Assumes Vulkan lists the GPUs in the node's GPU order (NVIDIA's driver does; a CPU device such
// as llvmpipe comes after them). RTB_VULKAN_DEVICE=i overrides the mapping where it is wrong.
#pragma once

#include <cctype>
#include <cstddef>
#include <cstdlib>
#include <functional>
#include <string>

namespace rtb {

// The first entry of a comma-separated list of indices, or -1 when it is not a plain index (e.g. a
// GPU UUID in CUDA_VISIBLE_DEVICES).
inline int firstIndex(const char* list) {
  if (!list) return -1;
  std::string first(list);
  first = first.substr(0, first.find(','));
  if (first.empty() || first.size() > 6) return -1;
  for (char c : first)
    if (!std::isdigit(static_cast<unsigned char>(c))) return -1;
  return std::atoi(first.c_str());
}

inline std::size_t listLength(const char* list) {
  std::size_t n = list && *list ? 1 : 0;
  for (const char* p = list; p && *p; ++p) n += *p == ',';
  return n;
}

// The Vulkan device index for this process given `visibleDevices` physical devices, or -1 when
// nothing assigns one (not under Slurm, no GPU requested): the caller's default choice then holds.
inline int assignedVulkanDevice(const std::function<const char*(const char*)>& env, std::size_t visibleDevices) {
  if (const int forced = firstIndex(env("RTB_VULKAN_DEVICE")); forced >= 0) return forced;
  const char* step = env("SLURM_STEP_GPUS");
  const char* gpus = step && *step ? step : env("SLURM_JOB_GPUS");
  if (!gpus || !*gpus) return -1;
  if (const int cuda = firstIndex(env("CUDA_VISIBLE_DEVICES")); cuda >= 0) return cuda;
  // No usable CUDA_VISIBLE_DEVICES: more devices than assigned means none is hidden.
  const int global = firstIndex(gpus);
  if (global < 0) return -1;
  return visibleDevices > listLength(gpus) ? global : 0;
}

inline int assignedVulkanDevice(std::size_t visibleDevices) {
  return assignedVulkanDevice([](const char* name) { return std::getenv(name); }, visibleDevices);
}

}  // namespace rtb
