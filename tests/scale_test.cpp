// What large (augmented) databases rely on: the component library fitted on a sample past 50,000
// frames still finds the clusters and counts every frame.
#include <gtest/gtest.h>

#include <random>

#include "helpers.h"
#include "mien/io/layout.h"
#include "mien/library/library.h"

namespace mien {
namespace {

TEST(ScaleTest, LibraryOnALargeDatabaseFindsTheBlobsAndCountsEveryFrame) {
  const Layout L = read_layout(default_layout_dir() + "/portrait.csv");
  const int N = 60000, K = 10, D = 2 * L.size();
  const Eigen::MatrixXd blob = 2.0 * test::gaussian(K, D, 5);  // K well-separated centres
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> pick(0, K - 1);
  std::normal_distribution<double> g(0, 0.01);
  Eigen::MatrixXd X(N, D);
  std::vector<int> truth(N);
  for (int i = 0; i < N; ++i) {
    truth[i] = pick(rng);
    for (int c = 0; c < D; ++c) X(i, c) = blob(truth[i], c) + g(rng);
  }
  const ComponentLibrary lib = ComponentLibrary::fit(X, L, K);
  ASSERT_EQ(lib.categories.size(), 3u);
  for (const auto& cat : lib.categories) {
    int total = 0;
    for (int n : cat.counts) total += n;
    EXPECT_EQ(total, N) << cat.name;  // every frame counted, not just the sample
    // Each found centre sits on one true blob (restricted to the category's points), and the
    // counts are the blobs' sizes.
    std::vector<int> size(K, 0);
    for (int t : truth) size[t]++;
    std::vector<int> used(K, 0);
    for (int j = 0; j < K; ++j) {
      double best = 1e9;
      int which = -1;
      for (int b = 0; b < K; ++b) {
        double d2 = 0;
        for (size_t p = 0; p < cat.points.size(); ++p)
          for (int a = 0; a < 2; ++a) d2 += std::pow(cat.centres(j, 2 * p + a) - blob(b, 2 * cat.points[p] + a), 2);
        if (d2 < best) best = d2, which = b;
      }
      EXPECT_LT(std::sqrt(best), 0.01) << cat.name << " centre " << j;
      EXPECT_EQ(cat.counts[j], size[which]) << cat.name << " centre " << j;
      used[which]++;
    }
    for (int b = 0; b < K; ++b) EXPECT_EQ(used[b], 1) << cat.name << " blob " << b;
  }
}

}  // namespace
}  // namespace mien
