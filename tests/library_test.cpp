// Tests of the component library: k-means against brute force, the library's categories,
// placing components by their anchors, serialisation.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <random>
#include <set>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/io/layout.h"
#include "mien/library/library.h"
#include "mien/mocap/frames.h"

namespace mien {
namespace {

// n points around each of `blobs` centres spaced `gap` apart in D dimensions.
Eigen::MatrixXd blobs(int n, int blobs, int D, double gap, double spread, unsigned seed, std::vector<int>* truth = nullptr) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd C(blobs, D);
  for (Eigen::Index i = 0; i < C.size(); ++i) C.data()[i] = gap * g(rng);
  Eigen::MatrixXd X(n * blobs, D);
  for (int b = 0; b < blobs; ++b)
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < D; ++j) X(b * n + i, j) = C(b, j) + spread * g(rng);
      if (truth) truth->push_back(b);
    }
  return X;
}

TEST(LibraryTest, KmeansLabelsAreTheBruteForceNearestCentres) {
  const Eigen::MatrixXd X = blobs(60, 6, 5, 1.0, 0.6, 1);  // overlapping: real work for Lloyd
  const KMeansResult r = kmeans(X, 8, 42);
  ASSERT_EQ(r.centres.rows(), 8);
  ASSERT_EQ(r.labels.size(), static_cast<size_t>(X.rows()));
  double objective = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    double best = 1e300;
    int arg = -1;
    for (int j = 0; j < 8; ++j) {
      const double d = (X.row(i) - r.centres.row(j)).squaredNorm();
      if (d < best) best = d, arg = j;
    }
    EXPECT_EQ(r.labels[i], arg) << "row " << i;
    objective += best;
  }
  EXPECT_NEAR(r.objective.back(), objective, 1e-9 * objective);
  // Converged: every centre is the mean of its rows.
  for (int j = 0; j < 8; ++j) {
    Eigen::RowVectorXd s = Eigen::RowVectorXd::Zero(X.cols());
    int n = 0;
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      if (r.labels[i] == j) s += X.row(i), ++n;
    ASSERT_GT(n, 0);
    EXPECT_EQ(n, r.counts[j]);
    EXPECT_LT((s / n - r.centres.row(j)).norm(), 1e-9);
  }
}

TEST(LibraryTest, KmeansObjectiveNeverIncreases) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    const Eigen::MatrixXd X = blobs(40, 5, 4, 0.8, 0.7, seed);
    const KMeansResult r = kmeans(X, 7, seed);
    ASSERT_GE(r.objective.size(), 2u);
    for (size_t i = 1; i < r.objective.size(); ++i) EXPECT_LE(r.objective[i], r.objective[i - 1] * (1 + 1e-12));
    EXPECT_LT(r.objective.back(), r.objective.front());
  }
}

TEST(LibraryTest, KmeansIsDeterministicAndFindsSeparatedBlobs) {
  std::vector<int> truth;
  const Eigen::MatrixXd X = blobs(30, 4, 3, 20.0, 0.1, 9, &truth);
  const KMeansResult a = kmeans(X, 4, 7), b = kmeans(X, 4, 7);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.centres, b.centres);
  // Each found cluster is exactly one true blob.
  std::set<std::pair<int, int>> pairs;
  for (size_t i = 0; i < truth.size(); ++i) pairs.insert({truth[i], a.labels[i]});
  EXPECT_EQ(pairs.size(), 4u);
  // K = N: every row its own centre, zero objective.
  const KMeansResult all = kmeans(X.topRows(12), 12, 3);
  EXPECT_NEAR(all.objective.back(), 0.0, 1e-12);
  EXPECT_THROW(kmeans(X, 0, 1), InvalidInput);
  EXPECT_THROW(kmeans(X.topRows(3), 4, 1), InvalidInput);
}

Layout shipped_portrait_layout() { return read_layout(default_layout_dir() + "/portrait.csv"); }

TEST(LibraryTest, LibraryHasThreeCategoriesOfTenComponents) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = blobs(50, 12, 2 * L.size(), 0.5, 0.1, 11);
  const ComponentLibrary lib = ComponentLibrary::fit(X, L);
  ASSERT_EQ(lib.categories.size(), 3u);
  const auto& le = lib.categories[lib.find("left_eye_area")];
  EXPECT_EQ(le.points.size(), L.in_region("left_eye").size() + L.in_region("left_brow").size());
  EXPECT_EQ(lib.categories[lib.find("mouth")].points.size(),
            L.in_region("upper_lip").size() + L.in_region("lower_lip").size());
  for (const auto& c : lib.categories) {
    EXPECT_EQ(c.centres.rows(), 10) << c.name;
    EXPECT_EQ(c.centres.cols(), static_cast<Eigen::Index>(2 * c.points.size()));
    int total = 0;
    for (size_t j = 0; j < c.counts.size(); ++j) {
      total += c.counts[j];
      if (j) {
        EXPECT_GE(c.counts[j - 1], c.counts[j]);  // largest cluster first
      }
    }
    EXPECT_EQ(total, X.rows());
  }
}

TEST(LibraryTest, PlaceWithoutTheAnchorsNamesKeepsTheCentroidAndTheRest) {
  // A layout whose points carry no anchor names (eye corners, nose base): place() keeps the
  // centroid of the points it replaces and the component's shape, and nothing else moves.
  Layout L = shipped_portrait_layout();
  for (int i = 0; i < L.size(); ++i) L.points[i].name = "p" + std::to_string(i), L.points[i].curve = "c";
  const Eigen::MatrixXd X = blobs(40, 12, 2 * L.size(), 0.5, 0.1, 12);
  const ComponentLibrary lib = ComponentLibrary::fit(X, L);
  const Eigen::RowVectorXd p = X.row(5), ref = X.row(6);
  for (int c = 0; c < 3; ++c) {
    const auto& cat = lib.categories[c];
    const Eigen::RowVectorXd out = lib.place(p, c, 7, ref, L);
    std::vector<char> in(L.size(), 0);
    for (int q : cat.points) in[q] = 1;
    Eigen::Vector2d before = Eigen::Vector2d::Zero(), after = Eigen::Vector2d::Zero();
    for (int q = 0; q < L.size(); ++q) {
      if (!in[q]) {
        EXPECT_EQ(out.segment<2>(2 * q), p.segment<2>(2 * q)) << q;
      } else {
        before += p.segment<2>(2 * q).transpose();
        after += out.segment<2>(2 * q).transpose();
      }
    }
    EXPECT_LT((before - after).norm(), 1e-9);  // centroid kept
    // The shape is the component's: differences between its points equal the centre's.
    const Eigen::RowVectorXd comp = cat.centres.row(7);
    for (size_t j = 1; j < cat.points.size(); ++j) {
      const Eigen::Vector2d d_out = (out.segment<2>(2 * cat.points[j]) - out.segment<2>(2 * cat.points[0])).transpose();
      const Eigen::Vector2d d_cmp = (comp.segment<2>(2 * j) - comp.segment<2>(0)).transpose();
      EXPECT_LT((d_out - d_cmp).norm(), 1e-9);
    }
  }
  EXPECT_THROW(lib.place(p, 3, 0, ref, L), InvalidInput);
  EXPECT_THROW(lib.place(p, 0, 10, ref, L), InvalidInput);
  EXPECT_THROW(lib.place(p.head(20), 2, 0, ref, L), InvalidInput);
  EXPECT_THROW(lib.place(p, 2, 0, ref.head(20), L), InvalidInput);
  Layout small = L;
  small.points.resize(40);  // fewer points than the library's categories use
  EXPECT_THROW(lib.place(p.head(80), 2, 0, ref.head(80), small), InvalidInput);
}

// The anchors' definition (issue 9, "Library parts that fit"), checked point by point on every
// component of the real library: an eye area's eye-corner midpoint and corner distance are the
// portrait's; the mouth's corner midpoint is under the nose base's centre, as far below it as in
// the component's frames (scaled by the face's inner-eye-corner distance), the upper lip never
// less than half the reference's gap below the nose; the shape is the component's, scaled; every
// other point is kept. On the neutral portrait and on a larger, shifted face.
TEST(LibraryTest, PlaceFollowsTheAnchorsDefinitionForEveryComponent) {
  MIEN_REQUIRE_DATA();
  const Layout& L = test::default_portrait();
  const ComponentLibrary lib = ComponentLibrary::fit(test::default_frames().portraits, L);
  const Eigen::RowVectorXd ref = portrait_of(test::default_kit().neutral().V, L);
  auto named = [&](const std::string& n) {
    if (const auto i = L.index_of(n)) return *i;
    ADD_FAILURE() << "no point " << n;
    return 0;
  };
  auto pt = [](const Eigen::RowVectorXd& x, int i) { return Eigen::Vector2d(x(2 * i), x(2 * i + 1)); };
  std::vector<int> nose;
  for (int i = 0; i < L.size(); ++i)
    if (L.points[i].curve == "nose_base") nose.push_back(i);
  ASSERT_FALSE(nose.empty());
  auto nose_centre = [&](const Eigen::RowVectorXd& x) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int i : nose) c += pt(x, i) / nose.size();
    return c;
  };
  const int eli = named("eye_left_inner_corner"), eri = named("eye_right_inner_corner");
  const int cl = named("lip_outer_corner_left"), cr = named("lip_outer_corner_right");
  const int lip = named("lip_outer_upper_4"), base = named("nose_base_2");
  // A face 15% larger and elsewhere on the page: the same placement, scaled and shifted with it.
  const double a = 1.15;
  const Eigen::Vector2d t(0.7, -0.4);
  Eigen::RowVectorXd grown = a * ref;
  for (int i = 0; i < L.size(); ++i) grown.segment<2>(2 * i) += t.transpose();
  const Eigen::RowVectorXd& big = grown;
  int clamped = 0;
  for (int c = 0; c < 3; ++c) {
    const ComponentCategory& cat = lib.categories[c];
    const bool mouth = cat.name == "mouth";
    for (int j = 0; j < cat.centres.rows(); ++j) {
      const std::string what = cat.name + " " + std::to_string(j);
      const Eigen::RowVectorXd comp = cat.centres.row(j);
      auto cpt = [&](int i) {
        const auto it = std::find(cat.points.begin(), cat.points.end(), i);
        EXPECT_NE(it, cat.points.end()) << i;
        return pt(comp, static_cast<int>(it - cat.points.begin()));
      };
      for (const Eigen::RowVectorXd* face : {&ref, &big}) {
        const Eigen::RowVectorXd& p = *face;
        const Eigen::RowVectorXd out = lib.place(p, c, j, ref, L);
        for (int i = 0; i < L.size(); ++i)
          if (!std::binary_search(cat.points.begin(), cat.points.end(), i)) {
            EXPECT_EQ(pt(out, i), pt(p, i)) << what << ": point " << i << " is not the component's";
          }
        double s;
        if (mouth) {
          s = (pt(p, eli) - pt(p, eri)).norm() / (pt(ref, eli) - pt(ref, eri)).norm();
          const Eigen::Vector2d mid = 0.5 * (pt(out, cl) + pt(out, cr));
          EXPECT_NEAR(mid.x(), nose_centre(p).x(), 1e-9) << what << ": centred under the nose";
          const double want = s * (0.5 * (cpt(cl) + cpt(cr)).y() - nose_centre(ref).y());
          const double min_gap = 0.5 * s * (ref(2 * base + 1) - ref(2 * lip + 1));
          const double gap = out(2 * base + 1) - out(2 * lip + 1);
          EXPECT_GE(gap, min_gap - 1e-9) << what << ": the upper lip over the nose";
          if (std::abs(gap - min_gap) < 1e-9) {  // pushed down from over the nose
            ++clamped;
            EXPECT_LE(mid.y() - nose_centre(p).y(), want + 1e-9) << what;
          } else {
            EXPECT_NEAR(mid.y() - nose_centre(p).y(), want, 1e-9) << what << ": as far below the nose as in its frames";
          }
        } else {
          int inner = -1, outer = -1;
          for (int i : cat.points) {
            if (L.points[i].name.find("inner_corner") != std::string::npos) inner = i;
            if (L.points[i].name.find("outer_corner") != std::string::npos) outer = i;
          }
          ASSERT_GE(inner, 0);
          ASSERT_GE(outer, 0);
          s = (pt(p, inner) - pt(p, outer)).norm() / (cpt(inner) - cpt(outer)).norm();
          EXPECT_LT((0.5 * (pt(out, inner) + pt(out, outer)) - 0.5 * (pt(p, inner) + pt(p, outer))).norm(), 1e-9) << what;
          EXPECT_NEAR((pt(out, inner) - pt(out, outer)).norm(), (pt(p, inner) - pt(p, outer)).norm(), 1e-9) << what;
          // The eye's corners are the portrait's (to the tilt the component's frames had).
          EXPECT_LT((pt(out, inner) - pt(p, inner)).norm(), 0.05 * a) << what;
          EXPECT_LT((pt(out, outer) - pt(p, outer)).norm(), 0.05 * a) << what;
        }
        // The component's shape, scaled to this face.
        for (size_t q = 1; q < cat.points.size(); ++q) {
          const Eigen::Vector2d d_out = pt(out, cat.points[q]) - pt(out, cat.points[0]);
          const Eigen::Vector2d d_cmp = pt(comp, static_cast<int>(q)) - pt(comp, 0);
          EXPECT_LT((d_out - s * d_cmp).norm(), 1e-9) << what << ": point " << cat.points[q];
        }
        if (face == &big) {  // scaled and shifted with the face
          const Eigen::RowVectorXd at_ref = lib.place(ref, c, j, ref, L);
          for (int i : cat.points)
            EXPECT_LT((pt(out, i) - (a * pt(at_ref, i) + t)).norm(), 1e-9) << what << ": point " << i;
        }
      }
    }
  }
  std::cout << "mouth components pushed down from over the nose: " << clamped / 2 << "\n";
}

TEST(LibraryTest, SerializeRoundTripsAndRejectsGarbage) {
  const Layout L = shipped_portrait_layout();
  const ComponentLibrary lib = ComponentLibrary::fit(blobs(30, 12, 2 * L.size(), 0.5, 0.1, 13), L);
  const std::string bytes = lib.serialize();
  const ComponentLibrary b = ComponentLibrary::deserialize(bytes);
  ASSERT_EQ(b.categories.size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(b.categories[c].name, lib.categories[c].name);
    EXPECT_EQ(b.categories[c].points, lib.categories[c].points);
    EXPECT_EQ(b.categories[c].centres, lib.categories[c].centres);
    EXPECT_EQ(b.categories[c].counts, lib.categories[c].counts);
  }
  EXPECT_THROW(ComponentLibrary::deserialize(bytes.substr(0, bytes.size() - 9)), InvalidInput);
  EXPECT_THROW(ComponentLibrary::deserialize(bytes + "zz"), InvalidInput);
}

TEST(LibraryTest, TenComponentsExplainMostOfEachAreaOnRealData) {
  MIEN_REQUIRE_DATA();
  const MotionFrames& f = test::default_frames();
  const ComponentLibrary lib = ComponentLibrary::fit(f.portraits, test::default_portrait());
  for (const auto& c : lib.categories) {
    Eigen::MatrixXd X(f.size(), 2 * c.points.size());
    for (size_t j = 0; j < c.points.size(); ++j) X.middleCols(2 * j, 2) = f.portraits.middleCols(2 * c.points[j], 2);
    // Ten centres leave under 20% of the spread one centre leaves (measured: 10–12%).
    const double one = kmeans(X, 1, 1).objective.back();
    double ten = 0;
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      double best = 1e300;
      for (Eigen::Index j = 0; j < c.centres.rows(); ++j) best = std::min(best, (X.row(i) - c.centres.row(j)).squaredNorm());
      ten += best;
    }
    EXPECT_LT(ten, 0.2 * one) << c.name;
    for (int n : c.counts) EXPECT_GT(n, 0) << c.name;
  }
  // Fixed seed: the same library again.
  const ComponentLibrary again = ComponentLibrary::fit(f.portraits, test::default_portrait());
  for (size_t c = 0; c < 3; ++c) EXPECT_EQ(again.categories[c].centres, lib.categories[c].centres);
}

}  // namespace
}  // namespace mien
