#pragma once
/// \file build_info.hpp
/// Versions of offroad and of the libraries it was built with.

#include <string>

namespace offroad {

/// offroad's version, "MAJOR.MINOR.PATCH".
std::string version();
/// The SUNDIALS version the library was built and linked against, e.g. "6.4.1".
std::string sundials_version();
/// The Eigen version the library was built with, e.g. "3.4.0".
std::string eigen_version();

/// The vector kernels value iteration runs: "avx512", "avx2" or "portable"
/// (one cell at a time). The widest this CPU runs, unless OFFROAD_SIMD (read
/// once) or set_kernels() names a narrower one. Every level gives the same
/// values and policy, bit for bit. Throws std::invalid_argument when
/// OFFROAD_SIMD holds another name.
std::string simd_level();
/// The widest level this CPU runs.
std::string simd_supported();
/// Sets the kernels of the solves that follow, for tests and benchmarks:
/// `simd` as OFFROAD_SIMD ("portable", "avx2", "avx512"; a level the CPU
/// lacks is lowered to what it runs; "" returns to the environment's), and
/// `dense_rows`, how many marked cells make a tile row be updated whole in
/// vector lanes (1 to 65, 65 meaning never, as OFFROAD_DENSE_ROWS; 0 returns
/// to the default). Throws std::invalid_argument for another value.
void set_kernels(const std::string& simd, int dense_rows);

}  // namespace offroad
