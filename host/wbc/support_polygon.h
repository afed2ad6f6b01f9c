// The support polygon of a standing body and the centre of mass's margin to
// its edge (docs/control.md, "CoM margin"). Pure functions over ground-plane
// points (x, y in metres), so that the geometry is tested on its own.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace vcanoid::host::wbc {

// The convex hull of `points`, counter-clockwise, without collinear points
// (Andrew's monotone chain). One or two points for degenerate input; empty
// for none.
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points);

// Signed distance from `p` to the edge of the convex polygon `hull` (as
// convex_hull returns it): > 0 inside, < 0 outside, 0 on the edge. A hull
// of one or two points has no inside: minus the distance to it. NaN for an
// empty hull.
double signed_distance_to_edge(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p);

}  // namespace vcanoid::host::wbc
