#include "mien/character/blocked_shapes.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "mien/core/errors.h"

namespace mien {

namespace {
constexpr int kRows = 3 * BlockedShapes::kBlock;  // floats per block

// The loop of sum(), plain and compiled for AVX2+FMA (the build targets plain x86-64). A shape
// of weight 0 is summed as well: skipping it cost more in mispredicted branches (129–148 µs
// against 105–115 µs for the kit's 41-of-53 shapes in use, same run).
struct SumArgs {
  const int* start;
  int blocks;
  const uint16_t* col;
  const int16_t* q;
  const float* ws;  // weight × step per shape
  float* d;
};

void sum_plain(const SumArgs& a) {
  for (int b = 0; b < a.blocks; ++b) {
    float acc[kRows] = {};
    for (int e = a.start[b]; e < a.start[b + 1]; ++e) {
      const float w = a.ws[a.col[e]];
      const int16_t* p = a.q + static_cast<std::ptrdiff_t>(kRows) * e;
      for (int r = 0; r < kRows; ++r) acc[r] += w * static_cast<float>(p[r]);
    }
    std::copy(acc, acc + kRows, a.d + static_cast<std::ptrdiff_t>(kRows) * b);
  }
}

[[gnu::target("avx2,fma")]] inline __m256 widen(const int16_t* p) {
  return _mm256_cvtepi32_ps(_mm256_cvtepi16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))));
}

// Aligned to a cache line: where the linker happened to put it (16 bytes either way) made this
// loop 70 or 90 µs a pose on the same source (two builds differing only in a path string).
[[gnu::target("avx2,fma"), gnu::aligned(64)]] void sum_avx2(const SumArgs& a) {
  for (int b = 0; b < a.blocks; ++b) {
    __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0;
    for (int e = a.start[b]; e < a.start[b + 1]; ++e) {
      const __m256 wv = _mm256_set1_ps(a.ws[a.col[e]]);
      const int16_t* p = a.q + static_cast<std::ptrdiff_t>(kRows) * e;
      a0 = _mm256_fmadd_ps(wv, widen(p), a0);
      a1 = _mm256_fmadd_ps(wv, widen(p + 8), a1);
      a2 = _mm256_fmadd_ps(wv, widen(p + 16), a2);
    }
    float* o = a.d + static_cast<std::ptrdiff_t>(kRows) * b;
    _mm256_storeu_ps(o, a0), _mm256_storeu_ps(o + 8, a1), _mm256_storeu_ps(o + 16, a2);
  }
}
}  // namespace

BlockedShapes::BlockedShapes(const Eigen::MatrixXf& basis) {
  if (basis.rows() % 3) throw InvalidInput("blocked shapes: the basis rows are not xyz triples");
  const int n = static_cast<int>(basis.rows() / 3), E = static_cast<int>(basis.cols());
  if (E > 65535) throw InvalidInput("blocked shapes: more than 65535 shapes");
  if (!basis.allFinite()) throw InvalidInput("blocked shapes: a shape has a non-finite displacement");
  if (E == 0 || n == 0) {  // nothing moves: an empty sum
    step_.assign(E, 0.0f);
    return;
  }
  step_.resize(E);
  for (int e = 0; e < E; ++e) step_[e] = basis.col(e).cwiseAbs().maxCoeff() / 32767.0f;
  // In double and clamped: a step that is a subnormal float must not wrap the int16.
  auto quant = [&](Eigen::Index r, int e) -> int16_t {
    if (!(step_[e] > 0)) return 0;
    const double v = std::round(double(basis(r, e)) / double(step_[e]));
    return static_cast<int16_t>(std::clamp(v, -32767.0, 32767.0));
  };
  // Which shapes move each vertex (after rounding); vertices sorted by that set sit with
  // vertices moved by the same shapes, so a block's shape list is short.
  const int words = (E + 63) / 64;
  std::vector<uint64_t> mask(static_cast<size_t>(n) * words, 0);
  for (int e = 0; e < E; ++e)
    for (int v = 0; v < n; ++v)
      if (quant(3 * v, e) || quant(3 * v + 1, e) || quant(3 * v + 2, e)) mask[v * words + e / 64] |= 1ull << (e % 64);
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(), [&](int a, int b) {
    const uint64_t *ma = mask.data() + static_cast<size_t>(a) * words, *mb = mask.data() + static_cast<size_t>(b) * words;
    return std::lexicographical_compare(ma, ma + words, mb, mb + words);
  });
  for (int s0 = 0; s0 < n; s0 += kBlock) {
    const int s1 = std::min(n, s0 + kBlock);
    for (int e = 0; e < E; ++e) {
      bool moves = false;
      for (int s = s0; s < s1 && !moves; ++s) moves = mask[order_[s] * words + e / 64] >> (e % 64) & 1;
      if (!moves) continue;
      col_.push_back(static_cast<uint16_t>(e));
      for (int s = s0; s < s0 + kBlock; ++s)
        for (int k = 0; k < 3; ++k) q_.push_back(s < s1 ? quant(3 * order_[s] + k, e) : int16_t{0});
    }
    block_start_.push_back(static_cast<int>(col_.size()));
  }
}

void BlockedShapes::sum(const Eigen::VectorXd& w, Eigen::VectorXf& d) const {
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  sum_with(w, d, avx2);
}

void BlockedShapes::sum_portable(const Eigen::VectorXd& w, Eigen::VectorXf& d) const { sum_with(w, d, false); }

void BlockedShapes::sum_with(const Eigen::VectorXd& w, Eigen::VectorXf& d, bool avx2) const {
  if (w.size() != num_shapes())
    throw InvalidInput("expression weights: " + std::to_string(w.size()) + " given, expected " +
                       std::to_string(num_shapes()));
  thread_local std::vector<float> ws;
  ws.resize(step_.size());
  for (size_t e = 0; e < step_.size(); ++e) ws[e] = static_cast<float>(w(e)) * step_[e];
  d.resize(sum_size());
  const SumArgs a{block_start_.data(), static_cast<int>(block_start_.size()) - 1, col_.data(), q_.data(), ws.data(),
                  d.data()};
  (avx2 ? sum_avx2 : sum_plain)(a);
}

double BlockedShapes::error_bound(const Eigen::VectorXd& w) const {
  double b = 0;
  for (size_t e = 0; e < step_.size() && e < static_cast<size_t>(w.size()); ++e) b += std::abs(w(e)) * step_[e] / 2;
  return b;
}

}  // namespace mien
