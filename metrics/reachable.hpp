#pragma once
// The reachable floor of the paper's section 7: the cells a disc of the robot's radius can touch
// while its centre stays in the connected piece of configuration space that holds the start.
// Pure function over a raster; the caller supplies the clearance of every cell centre.

#include <cstdint>
#include <span>
#include <vector>

namespace coverd::metrics {

struct ClearanceRaster {
  int cols = 0;
  int rows = 0;
  double cell_m = 0.0;
  // Signed distance (m) from each cell centre to the nearest wall or obstacle edge, <= 0 (not
  // floor) inside an obstacle or on an edge; row-major from y = 0 as in CoverageGrid.
  std::span<const double> clearance_m;
};

// One byte a cell, 1 = reachable. Configuration space: cell centres with clearance >= radius_m,
// 8-connected, the piece holding (start_col, start_row) or, when that centre is just outside,
// a neighbouring configuration cell. A configuration cell q with clearance c_q >= r lets the disc
// touch every point within c_q of q (its centre can move up to c_q - r towards the point), so
// the result is the union of those discs: a Felzenszwalb-Huttenlocher transform of the power
// distance |p - q|^2 - c_q^2, O(cells). All zero when no start cell is in configuration space.
// Throws std::invalid_argument when the raster's size does not match cols x rows.
std::vector<std::uint8_t> reachable_cells(const ClearanceRaster& raster, double radius_m,
                                          int start_col, int start_row);

}  // namespace coverd::metrics
