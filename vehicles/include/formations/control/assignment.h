#pragma once
/// @file
/// Slot assignment for followers that acquire a formation together.
#include <vector>

namespace formations::control {

/// Minimum-cost perfect assignment (Hungarian method, O(n³)) for a square cost matrix given
/// row-major as cost[r][c]. Returns, for each row, its column. With Euclidean distances as cost
/// the straight segments from rows to their columns never cross (a minimum-length matching has
/// no crossing pair, or uncrossing it would shorten it).
std::vector<int> minimumCostAssignment(const std::vector<std::vector<double>>& cost);

}  // namespace formations::control
