// An Embree 3 device with the one error callback of the Embree tutorials and a memory monitor:
// Embree errors are recorded (never thrown through Embree's C frames) and turned into rtb::Error by
// throwIfError() after each API phase; allocations beyond a byte limit are refused, so a build that
// would not fit fails with RTC_ERROR_OUT_OF_MEMORY instead of an abort.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include <embree3/rtcore.h>

namespace rtb {

class EmbreeDevice {
 public:
  // limitBytes: the most Embree may hold at once (0: no limit). Throws rtb::Error when Embree
  // cannot create a device (e.g. an unsupported CPU).
  explicit EmbreeDevice(std::uint64_t limitBytes = 0);
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;

  RTCDevice handle() const { return m_device; }
  // Throws rtb::Error naming `during` and the first Embree error recorded since the last call.
  void throwIfError(const std::string& during);
  bool rayMaskSupported() const;
  void setLimit(std::uint64_t limitBytes) { m_limit = std::int64_t(limitBytes); }

  // Bytes Embree holds now, and the most it held since resetPeak().
  std::int64_t bytesInUse() const { return m_bytes.load(); }
  std::int64_t peakBytes() const { return m_peak.load(); }
  void resetPeak() { m_peak.store(m_bytes.load()); }

 private:
  static void onError(void* self, RTCError code, const char* message);
  static bool onMemory(void* self, ssize_t bytes, bool post);

  RTCDevice m_device = nullptr;
  std::atomic<std::int64_t> m_limit{0};
  std::atomic<std::int64_t> m_bytes{0}, m_peak{0};
  std::mutex m_errorMutex;
  std::string m_error;  // first unreported error, empty when none
};

// Embree's name for an error code, e.g. "RTC_ERROR_OUT_OF_MEMORY".
const char* embreeErrorName(RTCError code);

}  // namespace rtb
