#include "embree/embree_device.h"

#include "rtb/error.h"

namespace rtb {

const char* embreeErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN:
      return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION:
      return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED:
      return "RTC_ERROR_CANCELLED";
  }
  return "RTC_ERROR (unknown code)";
}

EmbreeDevice::EmbreeDevice(std::uint64_t limitBytes) : m_limit(std::int64_t(limitBytes)) {
  m_device = rtcNewDevice(nullptr);
  if (!m_device)
    throw Error(std::string("cannot create an Embree device: ") + embreeErrorName(rtcGetDeviceError(nullptr)));
  rtcSetDeviceErrorFunction(m_device, &EmbreeDevice::onError, this);
  rtcSetDeviceMemoryMonitorFunction(m_device, &EmbreeDevice::onMemory, this);
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(m_device); }

void EmbreeDevice::onError(void* self, RTCError code, const char* message) {
  auto* d = static_cast<EmbreeDevice*>(self);
  std::lock_guard<std::mutex> lock(d->m_errorMutex);
  if (d->m_error.empty())
    d->m_error = std::string(embreeErrorName(code)) + (message && *message ? std::string(" (") + message + ")" : "");
}

// Called by Embree from any thread before (post = false) or after an allocation and after a free
// (bytes < 0). Returning false makes Embree raise RTC_ERROR_OUT_OF_MEMORY and not allocate.
bool EmbreeDevice::onMemory(void* self, ssize_t bytes, bool /*post*/) {
  auto* d = static_cast<EmbreeDevice*>(self);
  const std::int64_t now = d->m_bytes.fetch_add(bytes) + bytes;
  const std::int64_t limit = d->m_limit.load();
  if (bytes > 0 && limit > 0 && now > limit) {
    d->m_bytes.fetch_sub(bytes);
    return false;
  }
  std::int64_t peak = d->m_peak.load();
  while (now > peak && !d->m_peak.compare_exchange_weak(peak, now)) {
  }
  return true;
}

void EmbreeDevice::throwIfError(const std::string& during) {
  std::string error;
  {
    std::lock_guard<std::mutex> lock(m_errorMutex);
    error.swap(m_error);
  }
  if (!error.empty()) throw Error("Embree failed during " + during + ": " + error);
}

bool EmbreeDevice::rayMaskSupported() const {
  return rtcGetDeviceProperty(m_device, RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED) != 0;
}

}  // namespace rtb
