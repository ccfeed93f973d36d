// The character fit: closest points against brute force, bad input, and the whole fit on the
// test character (an ICT person remeshed, with the exact displacement of every expression).
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <random>

#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/draw/render.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/check.h"
#include "mien/fit/fit.h"
#include "mien/fit/surface.h"
#include "mien/io/layout.h"

namespace mien {
namespace {

// A UV sphere as triangles, counter-clockwise seen from outside.
void sphere_mesh(int rings, int segs, double r, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V = test::sphere_points(rings, segs, r);
  std::vector<Eigen::Vector3i> t;
  const int south = static_cast<int>(V.rows()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segs + (j % segs); };
  for (int j = 0; j < segs; ++j) t.emplace_back(0, ring(1, j + 1), ring(1, j));
  for (int i = 1; i < rings - 1; ++i)
    for (int j = 0; j < segs; ++j) {
      t.emplace_back(ring(i, j), ring(i, j + 1), ring(i + 1, j));
      t.emplace_back(ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j));
    }
  for (int j = 0; j < segs; ++j) t.emplace_back(south, ring(rings - 1, j), ring(rings - 1, j + 1));
  F.resize(t.size(), 3);
  for (size_t k = 0; k < t.size(); ++k) F.row(k) = t[k].transpose();
  // Make the winding outward whatever the parametrisation's handedness.
  const Eigen::Vector3d a = V.row(F(0, 0)), b = V.row(F(0, 1)), c = V.row(F(0, 2));
  if ((b - a).cross(c - a).dot(a + b + c) < 0) F.col(1).swap(F.col(2));
}

TEST(FitTest, ClosestPointOnTriangleMatchesDenseSampling) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    Eigen::Vector3d bary;
    const Eigen::Vector3d q = closest_on_triangle(p, a, b, c, bary);
    EXPECT_NEAR(bary.sum(), 1.0, 1e-12);
    EXPECT_GE(bary.minCoeff(), -1e-12);
    EXPECT_LT((bary[0] * a + bary[1] * b + bary[2] * c - q).norm(), 1e-12);
    double best = std::numeric_limits<double>::infinity();
    const int n = 200;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double s = double(i) / n, t = double(j) / n;
        best = std::min(best, ((1 - s - t) * a + s * b + t * c - p).norm());
      }
    EXPECT_LE((q - p).norm(), best + 1e-12);
    EXPECT_GE((q - p).norm(), best - 0.02);  // the grid's own resolution
  }
}

TEST(FitTest, SurfaceSearchMatchesBruteForce) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  sphere_mesh(16, 24, 5.0, V, F);
  const SurfaceSearch s(V, F);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-7, 7);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const SurfacePoint exhaustive = closest_point_exhaustive(V, F, p);
    const double best = (exhaustive.on(V, F) - p).norm();
    const ClosestPoint c = s.query(p);
    EXPECT_NEAR(c.distance, best, 1e-9) << "query " << k;
    EXPECT_FALSE(c.on_boundary);  // a closed sphere has no border
    EXPECT_LT((c.at.on(V, F) - c.point).norm(), 1e-9);
  }
}

TEST(FitTest, ARayMeetsTheFirstTriangle) {
  Eigen::MatrixXd V(6, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0,  // z = 0
      0, 0, 2, 1, 0, 2, 0, 1, 2;   // z = 2, nearer a camera at +z
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  const std::optional<RayHit> hit = first_ray_hit(V, F, Eigen::Vector3d(0.25, 0.5, 10), Eigen::Vector3d(0, 0, -1));
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->at.triangle, 1) << "the front one";
  EXPECT_NEAR(hit->distance, 8, 1e-12);
  EXPECT_NEAR((hit->at.on(V, F) - Eigen::Vector3d(0.25, 0.5, 2)).norm(), 0, 1e-12);
  EXPECT_EQ(hit->at.vertex, 5) << "(0.25, 0.5) is nearest the corner (0, 1)";
  EXPECT_FALSE(first_ray_hit(V, F, Eigen::Vector3d(0.8, 0.8, 10), Eigen::Vector3d(0, 0, -1))) << "outside both";
  EXPECT_FALSE(first_ray_hit(V, F, Eigen::Vector3d(0.25, 0.5, 10), Eigen::Vector3d(0, 0, 1))) << "pointing away";
  EXPECT_FALSE(first_ray_hit(V, F, Eigen::Vector3d(-1, 0.25, 0), Eigen::Vector3d(1, 0, 0))) << "edge-on";
  Eigen::MatrixXi bad = F;
  bad(1, 2) = 6;  // past the 6 vertices
  EXPECT_THROW(first_ray_hit(V, bad, Eigen::Vector3d(0.25, 0.5, 10), Eigen::Vector3d(0, 0, -1)), InvalidInput);
  EXPECT_THROW(closest_point_exhaustive(V, bad, Eigen::Vector3d::Zero()), InvalidInput);
  EXPECT_THROW(closest_point_exhaustive(V, Eigen::MatrixXi(0, 3), Eigen::Vector3d::Zero()), InvalidInput);
}

TEST(FitTest, RaysAtASphereHitItsNearSideAtAnyScale) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  sphere_mesh(16, 24, 5.0, V, F);
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d from = 20 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d aim = 2 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();  // inside the sphere
    const Eigen::Vector3d dir = (aim - from).normalized();
    const std::optional<RayHit> hit = first_ray_hit(V, F, from, dir);
    ASSERT_TRUE(hit) << "ray " << k;
    const Eigen::Vector3d p = hit->at.on(V, F);
    EXPECT_LT((from + hit->distance * dir - p).norm(), 1e-9) << "the point is on the ray";
    // The polygon lies between the sphere and its inscribed radius; its near side is met first.
    EXPECT_LE(p.norm(), 5 + 1e-9);
    EXPECT_GT(p.norm(), 4.8);
    EXPECT_LT(p.dot(dir), 0) << "the near side";
    // Metres or centimetres: the same triangle at the same weights.
    const std::optional<RayHit> small = first_ray_hit(V * 0.01, F, from * 0.01, dir);
    ASSERT_TRUE(small);
    EXPECT_EQ(small->at.triangle, hit->at.triangle);
    EXPECT_NEAR(small->distance, hit->distance * 0.01, 1e-9);
  }
}

TEST(FitTest, FindHeadKeepsAHeadAndCropsABody) {
  Eigen::MatrixXd head = test::gaussian(500, 3, 3) * 8.0;  // head-sized: kept whole
  EXPECT_EQ(find_head(head).size(), 500u);
  // A "body": a 170 cm column of points with a head-sized blob on top.
  Eigen::MatrixXd body(2000, 3);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 2000; ++i) body.row(i) << 40 * (u(rng) - 0.5), 170 * u(rng), 10 * (u(rng) - 0.5);
  const std::vector<int> h = find_head(body);
  ASSERT_FALSE(h.empty());
  for (int v : h) EXPECT_GT(body(v, 1), 170 * 0.84);
}

class FitData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!test::have_default_data()) return;
    kit_ = std::make_unique<FaceKit>(FaceKit::load(dir()));
  }
  static void TearDownTestSuite() { kit_.reset(); }
  static std::string dir() { return test::data_dir() + "/ICT-FaceKit/FaceXModel"; }
  static std::string character() { return test::data_dir() + "/test-characters/ict_person_remeshed"; }
  static Layout markers() { return read_layout(default_layout_dir() + "/markers.csv"); }
  static Layout portrait() { return read_layout(default_layout_dir() + "/portrait.csv"); }
  static std::unique_ptr<FaceKit> kit_;
};
std::unique_ptr<FaceKit> FitData::kit_;

TEST_F(FitData, ASphereIsNoFace) {
  MIEN_REQUIRE_DATA();
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  sphere_mesh(24, 32, 10.0, V, F);
  // No detector result: a clear NoFaceFound.
  const LandmarkCallback none = [](const FrontalImage&) { return Eigen::MatrixXd(); };
  EXPECT_THROW(fit_character(*kit_, dir(), markers(), portrait(), V, F, nullptr, none), NoFaceFound);
  // Landmarks scattered over the sphere do not look like a face either.
  std::vector<int> ids;
  for (int i = 0; i < 68; ++i) ids.push_back((i * 97) % static_cast<int>(V.rows()));
  Eigen::MatrixXd P(68, 3);
  for (int i = 0; i < 68; ++i) P.row(i) = V.row(ids[i]);
  const FitLandmarks L = landmarks_from_points(P, V, F);
  EXPECT_THROW(fit_character(*kit_, dir(), markers(), portrait(), V, F, &L), NoFaceFound);
  // Nothing to find landmarks with: a clear InvalidInput.
  EXPECT_THROW(fit_character(*kit_, dir(), markers(), portrait(), V, F, nullptr), InvalidInput);
}

TEST_F(FitData, BadMeshesAndLandmarkFilesAreRefused) {
  MIEN_REQUIRE_DATA();
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  sphere_mesh(8, 8, 10.0, V, F);
  Eigen::MatrixXd bad = V;
  bad(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit_character(*kit_, dir(), markers(), portrait(), bad, F, nullptr), InvalidInput);
  Eigen::MatrixXi badF = F;
  badF(0, 0) = static_cast<int>(V.rows());
  EXPECT_THROW(fit_character(*kit_, dir(), markers(), portrait(), V, badF, nullptr), InvalidInput);

  const std::string d = test::temp_dir("fit_landmarks");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(d + "/" + name) << text;
    return d + "/" + name;
  };
  std::string few = "index,x,y,z\n";
  for (int i = 0; i < 10; ++i) few += std::to_string(i) + ",1,2,3\n";
  EXPECT_THROW(read_landmarks(write("few.csv", few), V, F), InvalidInput);
  std::string ids;
  for (int i = 0; i < 68; ++i) ids += std::to_string(i % V.rows()) + "\n";
  EXPECT_EQ(read_landmarks(write("ids.csv", ids), V, F).points.rows(), 68);
  EXPECT_THROW(read_landmarks(write("range.csv", "99999\n" + ids), V, F), InvalidInput);
  EXPECT_THROW(read_landmarks(write("junk.csv", ids + "1,abc,3\n"), V, F), InvalidInput);
  // Written landmarks read back to the same points.
  const FitLandmarks L = read_landmarks(d + "/ids.csv", V, F);
  write_landmarks(d + "/out.csv", L);
  const FitLandmarks L2 = read_landmarks(d + "/out.csv", V, F);
  EXPECT_LT((L.points - L2.points).cwiseAbs().maxCoeff(), 1e-6);
  std::filesystem::remove_all(d);
}

// The measured property of issue 10: transferred expressions match the truth to ≤ 10%
// (Σ‖error‖/Σ‖truth‖ over the face region), lids close on blink and lips part on jaw open.
TEST_F(FitData, TestCharacterExpressionsMatchTheTruth) {
  MIEN_REQUIRE_DATA();
  if (!std::filesystem::exists(character() + ".obj.gz") && !std::filesystem::exists(character() + ".obj"))
    GTEST_SKIP() << "test character missing: run scripts/fetch-data";
  const TestCharacter ch = read_test_character(character());
  const std::vector<int> lm = kit_landmark_vertices(dir());
  Eigen::VectorXd res;
  const FitLandmarks L = oracle_landmarks(*kit_, lm, ch, &res);
  EXPECT_LT(res.maxCoeff(), 0.1);  // the oracle placed every landmark (< 1 mm off in signature)
  const FitResult fit = fit_character(*kit_, dir(), markers(), portrait(), ch.V, ch.F, &L);
  const TransferError e = transfer_error(fit, ch);
  EXPECT_LE(e.overall_relative, 0.10);
  for (size_t i = 0; i < e.names.size(); ++i) EXPECT_LE(e.relative[i], 0.30) << e.names[i];
  EXPECT_GT(fit.residuals.coverage, 0.95);
  EXPECT_EQ(fit.markers.size(), 90u);
  EXPECT_EQ(fit.portrait.size(), 71u);
  EXPECT_EQ(fit.deltas.rows(), 3 * ch.V.rows());
  EXPECT_EQ(fit.deltas.cols(), kit_->num_expressions());

  // Lids: with a full blink the upper-lid landmarks come down to the lower ones (< 2 mm apart
  // in y); at rest they are apart. Lips: jaw open parts the inner-lip landmarks by > 5 mm.
  auto at = [&](const Eigen::MatrixXd& P, int l) { return L.on_mesh[l].on(P, ch.F); };
  auto weights = [&](std::initializer_list<const char*> names) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(kit_->num_expressions());
    for (const char* n : names) w[kit_->expression_index(n)] = 1;
    return w;
  };
  const Eigen::MatrixXd blink = fit.pose(weights({"eyeBlink_L", "eyeBlink_R"}));
  Eigen::MatrixXd truth_blink = ch.V;
  for (size_t e = 0; e < ch.expressions.size(); ++e)
    if (ch.expressions[e] == "eyeBlink_L" || ch.expressions[e] == "eyeBlink_R") truth_blink += ch.truth[e];
  for (auto [u, l] : {std::pair{37, 41}, std::pair{38, 40}, std::pair{43, 47}, std::pair{44, 46}}) {
    EXPECT_GT(at(ch.V, u).y() - at(ch.V, l).y(), 0.5) << "lid " << u << " open at rest";
    EXPECT_LT(std::abs(at(blink, u).y() - at(blink, l).y()), 0.2) << "lid " << u << " closed on blink; truth "
        << at(truth_blink, u).y() - at(truth_blink, l).y() << " rest " << at(ch.V, u).y() - at(ch.V, l).y();
  }
  const Eigen::MatrixXd jaw = fit.pose(weights({"jawOpen"}));
  EXPECT_LT((at(ch.V, 62) - at(ch.V, 66)).norm(), 0.3);
  EXPECT_GT((at(jaw, 62) - at(jaw, 66)).norm(), 0.5);
}

}  // namespace
}  // namespace mien
