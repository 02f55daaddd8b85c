#pragma once
// Any-angle search on one level of a prepared site map (control/route_map.hpp): line of sight
// through free cells, and Lazy Theta* (Nash, Koenig & Tovey, AAAI 2010) between two points.
// Pure: no I/O.
#include <optional>
#include <vector>

#include "control/geometry.hpp"
#include "control/route_map.hpp"

namespace agv {

/// True when every cell of `grid` the segment a → b touches is free. Points are in `grid`'s
/// cell units (cell (x, y) covers the closed square [x, x + 1] × [y, y + 1]); where the segment
/// passes through a cell corner both cells beside the corner must be free, so every point of the
/// segment lies in the closed square of a free cell.
bool line_of_sight(const ClearGrid& grid, Vec2 a, Vec2 b);

/// The shortest any-angle path Lazy Theta* finds on `grid` from `a` to `b` (cell units; both
/// must lie in free cells): its vertices, a first and b last, every leg in line of sight. The
/// vertices between are cell centres. Empty when b cannot be reached on this level. Moves
/// between cells are the 8 neighbours, diagonals only past two free cells (so the reachable
/// cells are the 4-connected region). Ties break on cell index: the result is deterministic.
std::vector<Vec2> any_angle_path(const ClearGrid& grid, Vec2 a, Vec2 b);

/// Drops every vertex of `path` the vertex before it can see past (greedy, from the front), so
/// no leg could be cut shorter by skipping a vertex. Cell units of `grid`.
void pull_string(const ClearGrid& grid, std::vector<Vec2>& path);

}  // namespace agv
