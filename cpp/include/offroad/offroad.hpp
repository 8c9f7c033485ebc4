#pragma once
/// \file offroad.hpp
/// Umbrella header: everything offroad's C++ library offers.

#include "offroad/build_info.hpp"
#include "offroad/errors.hpp"
#include "offroad/grid_graph.hpp"
#include "offroad/join_search.hpp"
#include "offroad/local_path.hpp"
#include "offroad/reeds_shepp.hpp"
#include "offroad/replanner.hpp"
#include "offroad/route_planner.hpp"
#include "offroad/simulation.hpp"
#include "offroad/surface.hpp"
#include "offroad/terrain_grid.hpp"
#include "offroad/threads.hpp"
#include "offroad/tiled.hpp"
#include "offroad/trajectory.hpp"
#include "offroad/vehicle.hpp"
