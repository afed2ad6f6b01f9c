// The support polygon and the signed distance to its edge
// (host/wbc/support_polygon.h): the geometry of the CoM margin.
#include "host/wbc/support_polygon.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace vcanoid::host::wbc {
namespace {

using V = Eigen::Vector2d;

// The four corners of a foot 0.22 m long and 0.1 m wide centred at (x, y).
std::vector<V> foot(double x, double y) {
  return {V(x - 0.11, y - 0.05), V(x + 0.11, y - 0.05), V(x + 0.11, y + 0.05), V(x - 0.11, y + 0.05)};
}

TEST(SupportPolygon, NoPointsGiveNoMargin) {
  EXPECT_TRUE(convex_hull({}).empty());
  EXPECT_TRUE(std::isnan(signed_distance_to_edge({}, V(0, 0))));
}

// A point or a line (a foot on its edge) has no inside: the margin is minus
// the distance to it, never positive.
TEST(SupportPolygon, APointOrALineHasNoInside) {
  EXPECT_NEAR(signed_distance_to_edge(convex_hull({V(1, 0)}), V(0, 0)), -1.0, 1e-12);
  const auto line = convex_hull({V(-1, 0), V(0, 0), V(1, 0)});
  EXPECT_EQ(line.size(), 2u) << "the middle point is collinear";
  EXPECT_NEAR(signed_distance_to_edge(line, V(0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(signed_distance_to_edge(line, V(0, 0.3)), -0.3, 1e-12);
  EXPECT_NEAR(signed_distance_to_edge(line, V(2, 0)), -1.0, 1e-12);
}

TEST(SupportPolygon, HullDropsInnerAndCollinearPointsAndRunsCounterClockwise) {
  std::vector<V> pts = foot(0, 0.09);
  pts.push_back(V(0, 0.09));  // inside
  pts.push_back(V(0, 0.04));  // on an edge
  pts.push_back(pts[0]);      // twice
  const auto h = convex_hull(pts);
  ASSERT_EQ(h.size(), 4u);
  double area2 = 0;
  for (size_t i = 0; i < h.size(); ++i) area2 += h[i].x() * h[(i + 1) % 4].y() - h[(i + 1) % 4].x() * h[i].y();
  EXPECT_NEAR(area2 / 2, 0.22 * 0.1, 1e-12) << "positive area: counter-clockwise";
}

// Two flat feet 0.18 m apart (centres at y = +-0.09): the hull spans both.
// Centred between them the margin is half the foot length (the nearest
// edges are the toes' and the heels'); beyond the toes it is negative by
// the overshoot; between the feet but level with a toe, 0.
TEST(SupportPolygon, CentredBetweenTwoFeetIsHalfTheFootLengthOutsideIsNegative) {
  std::vector<V> pts = foot(0, 0.09), right = foot(0, -0.09);
  pts.insert(pts.end(), right.begin(), right.end());
  const auto h = convex_hull(pts);
  ASSERT_EQ(h.size(), 4u);
  EXPECT_NEAR(signed_distance_to_edge(h, V(0, 0)), 0.11, 1e-12);
  EXPECT_NEAR(signed_distance_to_edge(h, V(0.05, 0.1)), 0.04, 1e-12) << "nearest: the outer side";
  EXPECT_NEAR(signed_distance_to_edge(h, V(0.11, 0)), 0.0, 1e-12);
  EXPECT_NEAR(signed_distance_to_edge(h, V(0.2, 0)), -0.09, 1e-12);
  EXPECT_NEAR(signed_distance_to_edge(h, V(0.14, 0.18)), -0.05, 1e-12) << "beyond a corner: the distance to it";
  // One foot: the middle of the body is outside it by the gap to its inner side.
  EXPECT_NEAR(signed_distance_to_edge(convex_hull(foot(0, 0.09)), V(0, 0)), -0.04, 1e-12);
}

}  // namespace
}  // namespace vcanoid::host::wbc
