#include <cmath>

#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/deform/deform.h"

using namespace mien;

TEST(DeformTest, InterpolatesMarkerDisplacementsAndHoldsAnchors) {
  const Eigen::MatrixXd V = test::sphere_points(16, 24, 10.0);
  std::vector<int> all(V.rows());
  for (int i = 0; i < V.rows(); ++i) all[i] = i;
  const std::vector<int> markers = farthest_point_sample(V, all, 30);
  std::vector<int> rest_of;
  for (int i : all)
    if (std::find(markers.begin(), markers.end(), i) == markers.end()) rest_of.push_back(i);
  const std::vector<int> anchors = farthest_point_sample(V, rest_of, 8);
  for (RbfKernel k : {RbfKernel::Linear, RbfKernel::Cubic}) {
    const MarkerDeformer d(V, markers, anchors, k);
    const Eigen::MatrixXd dM = test::gaussian(30, 3, 4) * 0.5;
    const Eigen::MatrixXd D = d.displacements(dM);
    for (int m = 0; m < 30; ++m) EXPECT_LT((D.row(markers[m]) - dM.row(m)).norm(), 1e-4);
    for (int a : anchors) EXPECT_LT(D.row(a).norm(), 1e-4);
    EXPECT_TRUE(d.deform(dM).isApprox(V + D, 1e-9));
  }
}

TEST(DeformTest, ReproducesRigidTranslationEverywhere) {
  // With a linear polynomial term, a uniform translation of all markers moves every vertex.
  const Eigen::MatrixXd V = test::sphere_points(10, 16, 5.0);
  std::vector<int> all(V.rows());
  for (int i = 0; i < V.rows(); ++i) all[i] = i;
  const std::vector<int> markers = farthest_point_sample(V, all, 20);
  const MarkerDeformer d(V, markers);
  Eigen::MatrixXd dM(20, 3);
  dM.rowwise() = Eigen::RowVector3d(0.3, -0.2, 0.1);
  const Eigen::MatrixXd D = d.displacements(dM);
  for (int v = 0; v < V.rows(); ++v) EXPECT_LT((D.row(v) - dM.row(0)).norm(), 1e-4);
}

TEST(DeformTest, MovableSubsetLeavesOthersAtRest) {
  const Eigen::MatrixXd V = test::sphere_points(10, 16, 5.0);
  std::vector<int> all(V.rows());
  for (int i = 0; i < V.rows(); ++i) all[i] = i;
  const std::vector<int> markers = farthest_point_sample(V, all, 20);
  const std::vector<int> movable(all.begin(), all.begin() + 50);
  const MarkerDeformer full(V, markers), part(V, markers, {}, RbfKernel::Linear, movable);
  const Eigen::MatrixXd dM = test::gaussian(20, 3, 8) * 0.2;
  const Eigen::MatrixXd a = full.deform(dM), b = part.deform(dM);
  EXPECT_TRUE(b.topRows(50).isApprox(a.topRows(50), 1e-6));
  EXPECT_TRUE(b.bottomRows(V.rows() - 50).isApprox(V.bottomRows(V.rows() - 50)));
}

TEST(DeformTest, RejectsDegenerateInput) {
  const Eigen::MatrixXd V = test::sphere_points(6, 8, 1.0);
  using Ids = std::vector<int>;
  EXPECT_THROW(MarkerDeformer(V, Ids{0, 1, 2}), InvalidInput);
  EXPECT_THROW(MarkerDeformer(V, Ids{0, 1, 2, 9999}), InvalidInput);
  EXPECT_THROW(MarkerDeformer(V, Ids{0, 0, 0, 0, 0}), SolverError);
  EXPECT_THROW(MarkerDeformer(V, Ids{0, 1, 0, 1, 2}), SolverError);  // 3 distinct positions
  Eigen::MatrixXd P = V.topRows(5);
  P(2, 0) = std::nan("");
  EXPECT_THROW(MarkerDeformer(V, P), InvalidInput);
}

// Markers that share a position (a coarse mesh: several layout markers on one vertex) are one
// centre moved by their mean: the deformer builds, the other markers are still interpolated
// exactly, and the shared point takes the mean of the displacements asked of it.
TEST(DeformTest, CoincidentMarkersMoveByTheirMean) {
  const Eigen::MatrixXd V = test::sphere_points(16, 24, 10.0);
  std::vector<int> all(V.rows());
  for (int i = 0; i < V.rows(); ++i) all[i] = i;
  std::vector<int> markers = farthest_point_sample(V, all, 30);
  markers.push_back(markers[3]);
  markers.push_back(markers[3]);
  markers.push_back(markers[7]);
  const int M = static_cast<int>(markers.size());
  const MarkerDeformer d(V, markers);
  const Eigen::MatrixXd dM = test::gaussian(M, 3, 5) * 0.5;
  const Eigen::MatrixXd D = d.displacements(dM);
  for (int m = 0; m < 30; ++m) {
    if (m == 3 || m == 7) continue;
    EXPECT_LT((D.row(markers[m]) - dM.row(m)).norm(), 1e-4) << m;
  }
  const Eigen::RowVector3d mean3 = (dM.row(3) + dM.row(30) + dM.row(31)) / 3, mean7 = (dM.row(7) + dM.row(32)) / 2;
  EXPECT_LT((D.row(markers[3]) - mean3).norm(), 1e-4);
  EXPECT_LT((D.row(markers[7]) - mean7).norm(), 1e-4);
  // A marker on an anchor: asked to move and to stay, it moves half way.
  const std::vector<int> anchors{markers[0], markers[29] + 1};
  const MarkerDeformer held(V, markers, anchors);
  const Eigen::MatrixXd H = held.displacements(dM);
  EXPECT_LT((H.row(markers[0]) - 0.5 * dM.row(0)).norm(), 1e-4);
  EXPECT_LT(H.row(markers[29] + 1).norm(), 1e-4);
}

// Markers given as points on the surface (barycentric in a triangle, not vertices) are
// interpolated where they lie: a vertex-id deformer and a point deformer with the same
// positions agree, and a point between vertices moves as asked.
TEST(DeformTest, MarkersAtSurfacePointsInterpolateThere) {
  const Eigen::MatrixXd V = test::sphere_points(16, 24, 10.0);
  std::vector<int> all(V.rows());
  for (int i = 0; i < V.rows(); ++i) all[i] = i;
  const std::vector<int> markers = farthest_point_sample(V, all, 30);
  Eigen::MatrixXd P(markers.size(), 3);
  for (size_t i = 0; i < markers.size(); ++i) P.row(i) = V.row(markers[i]);
  const Eigen::MatrixXd dM = test::gaussian(30, 3, 6) * 0.5;
  EXPECT_TRUE(MarkerDeformer(V, markers).displacements(dM).isApprox(MarkerDeformer(V, P).displacements(dM), 1e-6));
  // Move marker 0 to the midpoint of two of its vertex neighbours' positions, and make the
  // deformer's rest include that midpoint as a vertex to read the interpolant there.
  Eigen::MatrixXd W(V.rows() + 1, 3);
  W << V, 0.5 * (V.row(markers[0]) + V.row(markers[0] + 1));
  P.row(0) = W.row(V.rows());
  const Eigen::MatrixXd D = MarkerDeformer(W, P).displacements(dM);
  EXPECT_LT((D.row(V.rows()) - dM.row(0)).norm(), 1e-4);
  EXPECT_GT((D.row(markers[0]) - dM.row(0)).norm(), 1e-3);  // the vertex itself is not the marker now
}
