find_package(doctest REQUIRED)
include(doctest)

add_executable(offroad_tests
  main.cpp
  test_build_info.cpp
  test_grid_graph.cpp
  test_local_path.cpp
  test_parameters.cpp
  test_replanner.cpp
  test_retime.cpp
  test_reverse.cpp
  test_vehicle.cpp
  test_route_planner.cpp
  test_surface.cpp
  test_terrain_grid.cpp
  test_threads.cpp
  test_tiled.cpp
  test_asymmetric.cpp
  test_join_search.cpp
  test_memory.cpp)
target_link_libraries(offroad_tests PRIVATE offroad::offroad doctest::doctest)
target_compile_options(offroad_tests PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
offroad_sanitize(offroad_tests)
doctest_discover_tests(offroad_tests)
# The solvers' cases again with Dijkstra's binary heap in place of its buckets (both are exact: the same values,
# bit for bit, which these cases check against value iteration and full solves).
add_test(NAME "solvers_with_dijkstra_heap"
         COMMAND offroad_tests "--source-file=*test_route_planner.cpp,*test_asymmetric.cpp,*test_replanner.cpp,*test_tiled.cpp")
set_tests_properties("solvers_with_dijkstra_heap" PROPERTIES ENVIRONMENT "OFFROAD_DIJKSTRA=heap")
# And with each vector kernel of value iteration (issue 17), the portable one included, every marked tile row
# updated whole, and none (the cell-by-cell updates alone): all give the same values bit for bit. The
# sanitizer builds run the portable kernel and every row whole (the default run has the widest kernel).
set(OFFROAD_KERNEL_VARIANTS "OFFROAD_SIMD=portable" "OFFROAD_DENSE_ROWS=1")
if(NOT OFFROAD_SANITIZE)
  list(APPEND OFFROAD_KERNEL_VARIANTS "OFFROAD_SIMD=avx2" "OFFROAD_DENSE_ROWS=65")
endif()
foreach(variant IN LISTS OFFROAD_KERNEL_VARIANTS)
  string(REPLACE "=" "_" variant_name "${variant}")
  string(TOLOWER "${variant_name}" variant_name)
  add_test(NAME "solvers_with_${variant_name}"
           COMMAND offroad_tests "--source-file=*test_route_planner.cpp,*test_asymmetric.cpp,*test_replanner.cpp,*test_tiled.cpp")
  set_tests_properties("solvers_with_${variant_name}" PROPERTIES ENVIRONMENT "${variant}")
endforeach()

# Reeds-Shepp against OMPL (Debian libompl-dev): a test oracle only, built when
# OMPL is found; the library itself does not depend on it.
find_package(ompl CONFIG QUIET)
if(ompl_FOUND OR OMPL_FOUND)
  # Only libompl itself: its config also lists Boost's development libraries,
  # which the headers we use do not need.
  find_library(OFFROAD_OMPL_LIBRARY NAMES ompl PATHS ${OMPL_LIBRARY_DIRS} NO_DEFAULT_PATH)
endif()
if((ompl_FOUND OR OMPL_FOUND) AND OFFROAD_OMPL_LIBRARY)
  message(STATUS "offroad tests: OMPL ${OMPL_VERSION} found, building the Reeds-Shepp oracle test")
  add_executable(offroad_rs_oracle main.cpp test_reeds_shepp.cpp)
  target_include_directories(offroad_rs_oracle SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(offroad_rs_oracle PRIVATE offroad::offroad doctest::doctest ${OFFROAD_OMPL_LIBRARY})
  offroad_sanitize(offroad_rs_oracle)
  doctest_discover_tests(offroad_rs_oracle)
else()
  message(STATUS "offroad tests: OMPL not found (Debian: libompl-dev), skipping the Reeds-Shepp oracle test")
endif()
