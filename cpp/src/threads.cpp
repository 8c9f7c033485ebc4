#include "offroad/threads.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

namespace offroad {
namespace {

std::atomic<int> chosen{0};  // 0: the environment's default

/// A positive integer from the environment variable `name`, or 0 when unset or not one.
int from_env(const char* name) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0' || v < 1 || v > 1 << 20) return 0;
  return static_cast<int>(v);
}

int hardware() { return std::max(1, static_cast<int>(std::thread::hardware_concurrency())); }

int environment_default() {
  static const int value = [] {
    const int own = from_env("OFFROAD_THREADS");
    const int omp = from_env("OMP_NUM_THREADS");
    return own > 0 ? own : omp > 0 ? omp : hardware();
  }();
  return value;
}

}  // namespace

int max_threads() {
  const int n = chosen.load(std::memory_order_relaxed);
  return std::min(hardware(), n > 0 ? n : environment_default());
}

void set_max_threads(int n) {
  if (n < 0) throw std::invalid_argument("max_threads = " + std::to_string(n) + ": expected >= 1, or 0 for the default");
  chosen.store(n, std::memory_order_relaxed);
}

}  // namespace offroad
