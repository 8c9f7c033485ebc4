#pragma once
/// \file threads.hpp
/// How many threads a solve may use.
///
/// Value iteration and the graph's edge statistics run on two threads on grids
/// of 2^18 cells or more when this allows it. A process that runs several
/// solves side by side (a Dask worker among others on the same machine, a
/// pool of processes) should allow one. The default comes from the
/// environment when first asked for: OFFROAD_THREADS, else OMP_NUM_THREADS
/// (the variable Dask's nanny sets to 1 in the worker processes it starts),
/// else the hardware's threads; a value that is not a positive integer is
/// ignored. It never exceeds std::thread::hardware_concurrency().

namespace offroad {

/// The most threads a solve may use: 1 or more.
int max_threads();

/// Sets the most threads a solve may use (n >= 1), or goes back to the
/// environment's default with n = 0. Throws std::invalid_argument for n < 0.
/// Safe to call from any thread; solves already running keep their count.
void set_max_threads(int n);

}  // namespace offroad
