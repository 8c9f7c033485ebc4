#include "offroad/build_info.hpp"

#include <Eigen/Core>
#include <sundials/sundials_config.h>
#include <sundials/sundials_context.h>

#include <stdexcept>
#include <string>

#ifndef OFFROAD_VERSION
#define OFFROAD_VERSION "0.0.0"
#endif

namespace offroad {

std::string version() { return OFFROAD_VERSION; }

std::string sundials_version() {
  // Creating a context proves the library links and runs; the call differs
  // between SUNDIALS 6 (Debian 12) and 7 (Debian 13).
  SUNContext ctx = nullptr;
#if SUNDIALS_VERSION_MAJOR >= 7
  const int flag = SUNContext_Create(SUN_COMM_NULL, &ctx);
#else
  const int flag = SUNContext_Create(nullptr, &ctx);
#endif
  if (flag != 0 || ctx == nullptr) throw std::runtime_error("SUNContext_Create failed with flag " + std::to_string(flag));
  SUNContext_Free(&ctx);
  return SUNDIALS_VERSION;
}

std::string eigen_version() {
  return std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
         std::to_string(EIGEN_MINOR_VERSION);
}

}  // namespace offroad
