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
  EXPECT_THROW(MarkerDeformer(V, {0, 1, 2}), InvalidInput);
  EXPECT_THROW(MarkerDeformer(V, {0, 1, 2, 9999}), InvalidInput);
  EXPECT_THROW(MarkerDeformer(V, {0, 0, 0, 0, 0}), SolverError);
}
