#include "server/failpoint.h"

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>

namespace dem {

void Failpoint(const char* name) {
  static const std::string spec = [] {
    const char* env = std::getenv("DEMD_FAILPOINT");
    return std::string(env != nullptr ? env : "");
  }();
  if (spec.empty()) return;
  const size_t colon = spec.find(':');
  if (spec.compare(0, colon, name) != 0) return;
  static std::atomic<int> hits{0};
  const int target = colon == std::string::npos ? 1 : std::atoi(spec.c_str() + colon + 1);
  if (++hits != target) return;
  spdlog::warn("failpoint {} reached", name);
  spdlog::default_logger()->flush();
  for (;;) std::this_thread::sleep_for(std::chrono::seconds(60));
}

}  // namespace dem
