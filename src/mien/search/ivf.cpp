#include "mien/search/ivf.h"

#include <immintrin.h>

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

// The candidates a query keeps: the `size` smallest values seen, ascending (small: the probes or k).
struct Hit {
  float d2;
  int slot;  ///< a centre, or a stored point
  int cell;  ///< the stored point's cell (lists only)
};
inline void keep(std::vector<Hit>& best, Hit h) {
  size_t j = best.size() - 1;
  for (; j > 0 && best[j - 1].d2 > h.d2; --j) best[j] = best[j - 1];
  best[j] = h;
}

// m points stored by dimension (coordinate j of point i at X[j·stride + i]) against q:
// d² = max(0, norm_i − 2 x_i·q + qq), each kept in `best` when below its worst. Plain, and
// compiled for AVX2+FMA, where 8 points are compared with the worst at once (most are skipped).
struct Scan {
  const float* X;
  size_t stride;
  int m;
  const float* norm;
  int slot0, cell;
};
void scan_plain(const Scan& s, const float* q, int d, float qq, std::vector<Hit>& best) {
  for (int i0 = 0; i0 < s.m; i0 += 8) {
    const int n = std::min(8, s.m - i0);
    float acc[8] = {};
    for (int j = 0; j < d; ++j)
      for (int t = 0; t < n; ++t) acc[t] += s.X[j * s.stride + i0 + t] * q[j];
    for (int t = 0; t < n; ++t) {
      const float d2 = std::max(0.0f, s.norm[i0 + t] - 2 * acc[t] + qq);
      if (d2 < best.back().d2) keep(best, {d2, s.slot0 + i0 + t, s.cell});
    }
  }
}
[[gnu::target("avx2,fma")]] void scan_avx2(const Scan& s, const float* q, int d, float qq, std::vector<Hit>& best) {
  const __m256 minus2 = _mm256_set1_ps(-2.0f), vqq = _mm256_set1_ps(qq), zero = _mm256_setzero_ps();
  int i0 = 0;
  for (; i0 + 8 <= s.m; i0 += 8) {
    __m256 acc = zero;
    for (int j = 0; j < d; ++j) acc = _mm256_fmadd_ps(_mm256_loadu_ps(s.X + j * s.stride + i0), _mm256_set1_ps(q[j]), acc);
    const __m256 d2 = _mm256_max_ps(zero, _mm256_add_ps(_mm256_fmadd_ps(minus2, acc, _mm256_loadu_ps(s.norm + i0)), vqq));
    unsigned mask = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_cmp_ps(d2, _mm256_set1_ps(best.back().d2), _CMP_LT_OQ)));
    if (!mask) continue;
    alignas(32) float v[8];
    _mm256_store_ps(v, d2);
    for (; mask; mask &= mask - 1) {
      const int t = __builtin_ctz(mask);
      if (v[t] < best.back().d2) keep(best, {v[t], s.slot0 + i0 + t, s.cell});
    }
  }
  if (i0 < s.m) {  // the last < 8 points
    Scan tail = s;
    tail.X += i0, tail.norm += i0, tail.m -= i0, tail.slot0 += i0;
    scan_plain(tail, q, d, qq, best);
  }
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
  // The centres by dimension (ct_[j·L + c]), so the scan reads 8 centres a load.
  ct_.resize(static_cast<size_t>(L) * d_);
  cnorm_.resize(L);
  for (int c = 0; c < L; ++c) {
    float nn = 0;
    for (int j = 0; j < d_; ++j) {
      const float x = static_cast<float>(centres_(c, j));
      ct_[static_cast<size_t>(j) * L + c] = x, nn += x * x;
    }
    cnorm_[c] = nn;
  }
  // Every point into its cell's list.
  const std::vector<int> cell = nearest_centre(KdTree(centres_), P, order);  // order: any permutation of all rows
  list_start_.assign(L + 1, 0);
  for (int c : cell) ++list_start_[c + 1];
  std::partial_sum(list_start_.begin(), list_start_.end(), list_start_.begin());
  std::vector<int> fill(list_start_.begin(), list_start_.end() - 1);
  id_.resize(n);
  x_.resize(static_cast<size_t>(n) * d_);
  norm_.resize(n);
  // Each cell's points by dimension: coordinate j of the cell's i-th point at x_[s0·d + j·m + i].
  for (int i = 0; i < n; ++i) {
    const int c = cell[i], slot = fill[c]++;
    const int s0 = list_start_[c], m = list_start_[c + 1] - s0;
    id_[slot] = order[i];
    float nn = 0;
    for (int j = 0; j < d_; ++j) {
      const float x = static_cast<float>(P(order[i], j));
      x_[static_cast<size_t>(s0) * d_ + static_cast<size_t>(j) * m + (slot - s0)] = x, nn += x * x;
    }
    norm_[slot] = nn;
  }
}

IvfIndex::~IvfIndex() = default;
IvfIndex::IvfIndex(IvfIndex&&) noexcept = default;
IvfIndex& IvfIndex::operator=(IvfIndex&&) noexcept = default;

std::size_t IvfIndex::bytes() const {
  return (x_.size() + norm_.size() + ct_.size() + cnorm_.size()) * sizeof(float) +
         id_.size() * sizeof(int) + static_cast<std::size_t>(centres_.size()) * sizeof(double);
}

Neighbors IvfIndex::query(const Eigen::RowVectorXd& q, int k, int probes) const {
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return query_with(q, k, probes, avx2);
}

Neighbors IvfIndex::query_portable(const Eigen::RowVectorXd& q, int k, int probes) const {
  return query_with(q, k, probes, false);
}

Neighbors IvfIndex::query_with(const Eigen::RowVectorXd& q, int k, int probes, bool avx2) const {
  if (q.size() != d_) throw InvalidInput("IvfIndex: query has the wrong dimension");
  if (!q.allFinite()) throw InvalidInput("IvfIndex: query has non-finite coordinates");
  k = std::max(0, std::min(k, size()));
  if (k == 0) return {};
  const auto scan = avx2 ? scan_avx2 : scan_plain;
  thread_local std::vector<float> qf;
  qf.resize(d_);
  float qq = 0;
  for (int j = 0; j < d_; ++j) qf[j] = static_cast<float>(q(j)), qq += qf[j] * qf[j];
  // The probed cells: every centre's distance (4,000 × 12 floats at 10^6 frames; a tree over the
  // centres was slower: its noisy query opened many leaves).
  const int L = lists(), np = std::max(1, std::min(probes, L));
  const Hit none{std::numeric_limits<float>::infinity(), -1, -1};
  thread_local std::vector<Hit> near, best;
  near.assign(np, none);
  scan({ct_.data(), static_cast<size_t>(L), L, cnorm_.data(), 0, -1}, qf.data(), d_, qq, near);
  // Their lists, the k best kept.
  best.assign(k, none);
  for (const Hit& h : near) {
    if (h.slot < 0) continue;
    const int c = h.slot, s0 = list_start_[c], m = list_start_[c + 1] - s0;
    if (m == 0) continue;
    scan({&x_[static_cast<size_t>(s0) * d_], static_cast<size_t>(m), m, &norm_[s0], s0, c}, qf.data(), d_, qq, best);
  }
  // The winners' distances again, directly: the expansion above cancels digits for points far
  // from the origin, and an exact match must come out exactly 0.
  for (Hit& h : best) {
    if (h.slot < 0) continue;
    const int s0 = list_start_[h.cell], m = list_start_[h.cell + 1] - s0;
    const float* x = &x_[static_cast<size_t>(s0) * d_ + (h.slot - s0)];
    float e = 0;
    for (int j = 0; j < d_; ++j) e += (x[static_cast<size_t>(j) * m] - qf[j]) * (x[static_cast<size_t>(j) * m] - qf[j]);
    h.d2 = e;
  }
  std::stable_sort(best.begin(), best.end(), [](const Hit& a, const Hit& b) { return a.d2 < b.d2; });
  Neighbors out;
  for (const Hit& h : best)
    if (h.slot >= 0) out.index.push_back(id_[h.slot]), out.distance.push_back(std::sqrt(double(h.d2)));
  return out;
}

}  // namespace mien
