#include "mien/search/ivf.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <system_error>
#include <thread>

#include "mien/core/errors.h"

namespace mien {

namespace {
// The nearest centre of each row of X (one exact KD-tree query each; on every core: at 10^6
// points this is most of the build).
std::vector<int> nearest_centre(const KdTree& tree, const Eigen::MatrixXd& X, const std::vector<int>& rows) {
  std::vector<int> c(rows.size());
  const size_t n = rows.size();
  const size_t T = std::max<size_t>(1, std::min<size_t>(std::thread::hardware_concurrency(), n / 4096 + 1));
  auto part = [&](size_t t) {
    for (size_t i = n * t / T; i < n * (t + 1) / T; ++i) c[i] = tree.query(X.row(rows[i]), 1).index[0];
  };
  std::vector<std::thread> pool;
  size_t t = 1;
  try {
    for (; t < T; ++t) pool.emplace_back(part, t);
  } catch (const std::system_error&) {  // no thread to be had: the rest on this one
  }
  for (size_t u = t; u < T; ++u) part(u);
  part(0);
  for (auto& th : pool) th.join();
  return c;
}
}  // namespace

IvfIndex::IvfIndex(const Eigen::MatrixXd& P, const Options& o) : d_(static_cast<int>(P.cols())) {
  const int n = static_cast<int>(P.rows());
  if (n == 0 || d_ == 0) throw InvalidInput("IvfIndex: no points");
  if (!P.allFinite()) throw InvalidInput("IvfIndex: a point is not finite");
  if (o.lists < 0 || o.train_per_list < 1 || o.iterations < 0 || o.probes < 1)
    throw InvalidInput("IvfIndex: lists ≥ 0, train_per_list ≥ 1, iterations ≥ 0 and probes ≥ 1 are needed");
  const int L = o.lists > 0 ? std::min(o.lists, n)
                            : std::max(1, std::min(n / 8, static_cast<int>(std::lround(4 * std::sqrt(double(n))))));
  probes_ = std::min(o.probes, L);
  // k-means (Lloyd) on a random sample; the first L sample points start the centres.
  std::mt19937 rng(o.seed);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  const int S = static_cast<int>(std::min<long>(n, static_cast<long>(L) * o.train_per_list));
  for (int i = 0; i < S; ++i) std::swap(order[i], order[i + std::uniform_int_distribution<int>(0, n - 1 - i)(rng)]);
  const std::vector<int> sample(order.begin(), order.begin() + S);
  centres_.resize(L, d_);
  for (int c = 0; c < L; ++c) centres_.row(c) = P.row(sample[c]);
  for (int it = 0; it < o.iterations; ++it) {
    const std::vector<int> a = nearest_centre(KdTree(centres_), P, sample);
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(L, d_);
    std::vector<int> count(L, 0);
    for (int i = 0; i < S; ++i) sum.row(a[i]) += P.row(sample[i]), ++count[a[i]];
    for (int c = 0; c < L; ++c)  // an empty cell restarts at a random sample point
      centres_.row(c) = count[c] ? Eigen::RowVectorXd(sum.row(c) / count[c])
                                 : Eigen::RowVectorXd(P.row(sample[std::uniform_int_distribution<int>(0, S - 1)(rng)]));
  }
  cf_ = centres_.cast<float>();
  cnorm_ = cf_.rowwise().squaredNorm();
  // Every point into its cell's list.
  const std::vector<int> cell = nearest_centre(KdTree(centres_), P, order);  // order: any permutation of all rows
  list_start_.assign(L + 1, 0);
  for (int c : cell) ++list_start_[c + 1];
  std::partial_sum(list_start_.begin(), list_start_.end(), list_start_.begin());
  std::vector<int> fill(list_start_.begin(), list_start_.end() - 1);
  id_.resize(n);
  x_.resize(static_cast<size_t>(n) * d_);
  norm_.resize(n);
  for (int i = 0; i < n; ++i) {
    const int slot = fill[cell[i]]++;
    id_[slot] = order[i];
    for (int k = 0; k < d_; ++k) x_[static_cast<size_t>(slot) * d_ + k] = static_cast<float>(P(order[i], k));
    norm_[slot] = Eigen::Map<const Eigen::VectorXf>(&x_[static_cast<size_t>(slot) * d_], d_).squaredNorm();
  }
}

IvfIndex::~IvfIndex() = default;
IvfIndex::IvfIndex(IvfIndex&&) noexcept = default;
IvfIndex& IvfIndex::operator=(IvfIndex&&) noexcept = default;

std::size_t IvfIndex::bytes() const {
  return (x_.size() + norm_.size() + static_cast<std::size_t>(cf_.size() + cnorm_.size())) * sizeof(float) +
         id_.size() * sizeof(int) + static_cast<std::size_t>(centres_.size()) * sizeof(double);
}

Neighbors IvfIndex::query(const Eigen::RowVectorXd& q, int k, int probes) const {
  if (q.size() != d_) throw InvalidInput("IvfIndex: query has the wrong dimension");
  if (!q.allFinite()) throw InvalidInput("IvfIndex: query has non-finite coordinates");
  k = std::max(0, std::min(k, size()));
  // The probed cells: every centre's distance in one product (4,000 × 12 floats at 10^6 frames,
  // faster than a tree over the centres, whose noisy query opened many leaves).
  const Eigen::VectorXf qf = q.transpose().cast<float>();
  const float qq = qf.squaredNorm();
  const int np = std::max(1, std::min(probes, lists()));
  thread_local Eigen::VectorXf cd;
  thread_local std::vector<std::pair<float, int>> near;  // the np nearest centres, sorted
  cd.noalias() = cf_ * qf;
  near.assign(np, {std::numeric_limits<float>::infinity(), -1});
  for (int c = 0; c < lists(); ++c) {
    const float d2 = cnorm_(c) - 2 * cd(c);  // + |q|², the same for every centre
    if (!(d2 < near[np - 1].first)) continue;
    int j = np - 1;
    for (; j > 0 && near[j - 1].first > d2; --j) near[j] = near[j - 1];
    near[j] = {d2, c};
  }
  // |x − q|² = |x|² − 2 x·q + |q|²: one matrix-vector product per list (vectorised), then
  // the k best kept sorted by insertion (k is small).
  thread_local std::vector<std::pair<float, int>> best;
  best.assign(k, {std::numeric_limits<float>::infinity(), -1});
  if (k == 0) return {};
  thread_local Eigen::VectorXf dot;
  for (const auto& [cd2, c] : near) {
    if (c < 0) continue;
    const int s0 = list_start_[c], m = list_start_[c + 1] - s0;
    if (m == 0) continue;
    const Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(
        &x_[static_cast<size_t>(s0) * d_], m, d_);
    dot.noalias() = X * qf;
    for (int i = 0; i < m; ++i) {
      const float d2 = std::max(0.0f, norm_[s0 + i] - 2 * dot(i) + qq);
      if (!(d2 < best[k - 1].first)) continue;
      int j = k - 1;
      for (; j > 0 && best[j - 1].first > d2; --j) best[j] = best[j - 1];
      best[j] = {d2, s0 + i};
    }
  }
  // The winners' distances again, directly: the expansion above cancels digits for points far
  // from the origin, and an exact match must come out exactly 0.
  for (auto& [d2, slot] : best) {
    if (slot < 0) continue;
    const float* x = &x_[static_cast<size_t>(slot) * d_];
    float e = 0;
    for (int j = 0; j < d_; ++j) e += (x[j] - qf(j)) * (x[j] - qf(j));
    d2 = e;
  }
  std::stable_sort(best.begin(), best.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  Neighbors out;
  for (const auto& [d2, slot] : best)
    if (slot >= 0) out.index.push_back(id_[slot]), out.distance.push_back(std::sqrt(double(d2)));
  return out;
}

}  // namespace mien
