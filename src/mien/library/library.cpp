#include "mien/library/library.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "mien/core/errors.h"
#include "mien/io/binary.h"

namespace mien {

namespace {
constexpr uint32_t kFormat = 1;

// Nearest centre of every row (lowest index on ties) and its squared distance. Centre by centre
// over whole columns: X is column-major, and reading it row by row is strided (slow at 10^5+ rows).
void assign(const Eigen::MatrixXd& X, const Eigen::MatrixXd& C, std::vector<int>& labels,
            Eigen::VectorXd& d2) {
  const Eigen::Index N = X.rows();
  d2.setConstant(N, std::numeric_limits<double>::infinity());
  Eigen::VectorXd d(N);
  for (Eigen::Index j = 0; j < C.rows(); ++j) {
    d.setZero();
    for (Eigen::Index c = 0; c < X.cols(); ++c) {
      const double* x = X.col(c).data();
      const double cj = C(j, c);
      for (Eigen::Index i = 0; i < N; ++i) d(i) += (x[i] - cj) * (x[i] - cj);
    }
    for (Eigen::Index i = 0; i < N; ++i)
      if (d(i) < d2(i)) {
        d2(i) = d(i);
        labels[i] = static_cast<int>(j);
      }
  }
}

// A uniform double in [0,1) from the generator's raw output (same on every platform).
double uniform01(std::mt19937& rng) { return (rng() >> 5) * (1.0 / 134217728.0); }
}  // namespace

KMeansResult kmeans(const Eigen::MatrixXd& X, int K, unsigned seed, int max_iter) {
  const Eigen::Index N = X.rows(), D = X.cols();
  if (K < 1 || K > N) throw InvalidInput("kmeans: K = " + std::to_string(K) + " with " + std::to_string(N) + " rows");
  if (!X.allFinite()) throw InvalidInput("kmeans: non-finite data");
  std::mt19937 rng(seed);
  KMeansResult res;
  res.centres.resize(K, D);
  // k-means++: the first centre uniformly, each next one with probability ∝ squared distance.
  Eigen::VectorXd d2(N);
  int first = static_cast<int>(std::min<Eigen::Index>(N - 1, static_cast<Eigen::Index>(uniform01(rng) * N)));
  res.centres.row(0) = X.row(first);
  d2 = (X.rowwise() - X.row(first)).rowwise().squaredNorm();
  for (int j = 1; j < K; ++j) {
    const double total = d2.sum();
    Eigen::Index pick = 0;
    if (total > 0) {
      const double u = uniform01(rng) * total;
      double acc = 0;
      pick = N - 1;
      for (Eigen::Index i = 0; i < N; ++i) {
        acc += d2(i);
        if (acc > u && d2(i) > 0) {
          pick = i;
          break;
        }
      }
    } else {
      pick = static_cast<Eigen::Index>(uniform01(rng) * N);  // all rows coincide with centres
    }
    res.centres.row(j) = X.row(pick);
    d2 = d2.cwiseMin((X.rowwise() - X.row(pick)).rowwise().squaredNorm());
  }
  res.labels.assign(N, 0);
  assign(X, res.centres, res.labels, d2);
  res.objective.push_back(d2.sum());
  for (int it = 0; it < max_iter; ++it) {
    // Update: each centre moves to the mean of its rows; an empty cluster takes the farthest row.
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(K, D);
    std::vector<int> count(K, 0);
    for (Eigen::Index i = 0; i < N; ++i) count[res.labels[i]]++;
    for (Eigen::Index c = 0; c < D; ++c)  // column by column: X is column-major
      for (Eigen::Index i = 0; i < N; ++i) sum(res.labels[i], c) += X(i, c);
    for (int j = 0; j < K; ++j) {
      if (count[j] > 0) {
        res.centres.row(j) = sum.row(j) / count[j];
      } else {
        Eigen::Index far;
        d2.maxCoeff(&far);
        res.centres.row(j) = X.row(far);
        d2(far) = 0;
      }
    }
    const std::vector<int> before = res.labels;
    assign(X, res.centres, res.labels, d2);
    res.objective.push_back(d2.sum());
    res.iterations = it + 1;
    if (res.labels == before) break;
  }
  res.counts.assign(K, 0);
  for (int l : res.labels) res.counts[l]++;
  return res;
}

std::vector<std::pair<std::string, std::vector<std::string>>> default_categories() {
  return {{"left_eye_area", {"left_eye", "left_brow"}},
          {"right_eye_area", {"right_eye", "right_brow"}},
          {"mouth", {"upper_lip", "lower_lip"}}};
}

ComponentLibrary ComponentLibrary::fit(const Eigen::MatrixXd& portraits, const Layout& portrait, int K,
                                       unsigned seed,
                                       const std::vector<std::pair<std::string, std::vector<std::string>>>& cats) {
  if (portraits.cols() != 2 * portrait.size())
    throw InvalidInput("library: portraits have " + std::to_string(portraits.cols() / 2) + " points, the layout " +
                       std::to_string(portrait.size()));
  ComponentLibrary lib;
  for (size_t c = 0; c < cats.size(); ++c) {
    ComponentCategory cat;
    cat.name = cats[c].first;
    cat.regions = cats[c].second;
    for (const auto& r : cat.regions) {
      const auto idx = portrait.in_region(r);
      if (idx.empty()) throw InvalidInput("library: the portrait layout has no region " + r);
      cat.points.insert(cat.points.end(), idx.begin(), idx.end());
    }
    std::sort(cat.points.begin(), cat.points.end());
    Eigen::MatrixXd X(portraits.rows(), 2 * cat.points.size());
    for (size_t j = 0; j < cat.points.size(); ++j) X.middleCols(2 * j, 2) = portraits.middleCols(2 * cat.points[j], 2);
    // Past kMaxFitRows frames (augmented databases), k-means runs on an evenly strided sample and
    // the counts come from assigning every row: ten centres need no million rows (build time).
    constexpr Eigen::Index kMaxFitRows = 50000;
    KMeansResult km;
    if (X.rows() > kMaxFitRows) {
      Eigen::MatrixXd S(kMaxFitRows, X.cols());
      for (Eigen::Index i = 0; i < kMaxFitRows; ++i) S.row(i) = X.row(i * X.rows() / kMaxFitRows);
      km = kmeans(S, K, seed + static_cast<unsigned>(c));
      km.labels.assign(X.rows(), 0);
      Eigen::VectorXd d2(X.rows());
      assign(X, km.centres, km.labels, d2);
      km.counts.assign(K, 0);
      for (int l : km.labels) km.counts[l]++;
    } else {
      km = kmeans(X, K, seed + static_cast<unsigned>(c));
    }
    // Order components by cluster size, largest first, so component 0 is the most common.
    std::vector<int> order(K);
    for (int j = 0; j < K; ++j) order[j] = j;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return km.counts[a] > km.counts[b]; });
    cat.centres.resize(K, X.cols());
    for (int j = 0; j < K; ++j) {
      cat.centres.row(j) = km.centres.row(order[j]);
      cat.counts.push_back(km.counts[order[j]]);
    }
    lib.categories.push_back(std::move(cat));
  }
  return lib;
}

int ComponentLibrary::find(const std::string& name) const {
  for (int i = 0; i < static_cast<int>(categories.size()); ++i)
    if (categories[i].name == name) return i;
  return -1;
}

Eigen::RowVectorXd ComponentLibrary::centred(int category, int component) const {
  if (category < 0 || category >= static_cast<int>(categories.size()))
    throw InvalidInput("library: no category " + std::to_string(category));
  const ComponentCategory& cat = categories[category];
  if (component < 0 || component >= cat.centres.rows())
    throw InvalidInput("library: category " + cat.name + " has no component " + std::to_string(component));
  Eigen::RowVectorXd c = cat.centres.row(component);
  const Eigen::Index n = c.size() / 2;
  const Eigen::Vector2d mean = c.reshaped(2, n).rowwise().mean();
  for (Eigen::Index j = 0; j < n; ++j) c.segment<2>(2 * j) -= mean.transpose();
  return c;
}

namespace {
// The fallback for a layout without the anchors' names: the component translated so its centroid
// sits on the centroid of the points it replaces.
Eigen::RowVectorXd at_centroid(const Eigen::RowVectorXd& portrait, const ComponentCategory& cat,
                               const Eigen::RowVectorXd& centred) {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (int p : cat.points) centroid += portrait.segment<2>(2 * p).transpose();
  centroid /= static_cast<double>(cat.points.size());
  Eigen::RowVectorXd out = portrait;
  for (size_t j = 0; j < cat.points.size(); ++j)
    out.segment<2>(2 * cat.points[j]) = centred.segment<2>(2 * j) + centroid.transpose();
  return out;
}
}  // namespace

Eigen::RowVectorXd ComponentLibrary::place(const Eigen::RowVectorXd& portrait, int category, int component,
                                           const Eigen::RowVectorXd& reference, const Layout& L) const {
  const Eigen::RowVectorXd centre = centred(category, component);  // validates the indices
  const ComponentCategory& cat = categories[category];
  if (portrait.size() != 2 * L.size() || reference.size() != 2 * L.size())
    throw InvalidInput("library: portraits of " + std::to_string(portrait.size() / 2) + " and " +
                       std::to_string(reference.size() / 2) + " points, the layout has " + std::to_string(L.size()));
  const int maxp = *std::max_element(cat.points.begin(), cat.points.end());
  if (maxp >= L.size())  // a library read from a file, fitted on another layout
    throw InvalidInput("library: category " + cat.name + " has point " + std::to_string(maxp) +
                       ", the layout has " + std::to_string(L.size()));
  auto find = [&](const char* n) { return L.index_of(n).value_or(-1); };  // -1: a layout without it
  auto at = [](const Eigen::RowVectorXd& x, int i) { return Eigen::Vector2d(x(2 * i), x(2 * i + 1)); };
  const int li = find("eye_left_inner_corner"), ri = find("eye_right_inner_corner");
  if (li < 0 || ri < 0) return at_centroid(portrait, cat, centre);
  const double scale = (at(portrait, li) - at(portrait, ri)).norm() / std::max(1e-9, (at(reference, li) - at(reference, ri)).norm());
  const Eigen::RowVectorXd comp = cat.centres.row(component);  // as fitted: the reference face's frame
  auto comp_at = [&](int i) {
    const auto it = std::find(cat.points.begin(), cat.points.end(), i);
    return it == cat.points.end() ? Eigen::Vector2d(NAN, NAN) : at(comp, static_cast<int>(it - cat.points.begin()));
  };
  // The map x → scale·(x − from) + to, from the anchors' place in the component to the portrait.
  Eigen::Vector2d from, to;
  double s = scale;
  const bool mouth = std::find(cat.regions.begin(), cat.regions.end(), "upper_lip") != cat.regions.end();
  if (mouth) {
    // The nose base is not part of the mouth: its centroid in the reference stands for where the
    // component's frames had it (the nose hardly moves), and the mouth keeps its offset below it.
    std::vector<int> nose;
    for (int i = 0; i < L.size(); ++i)
      if (L.points[i].curve == "nose_base") nose.push_back(i);
    if (nose.empty()) return at_centroid(portrait, cat, centre);
    from = to = Eigen::Vector2d::Zero();
    for (int i : nose) from += at(reference, i) / nose.size(), to += at(portrait, i) / nose.size();
    // Centre under the nose: the component's corner midpoint goes to the nose's x.
    const int cl = find("lip_outer_corner_left"), cr = find("lip_outer_corner_right");
    if (cl >= 0 && cr >= 0 && std::isfinite(comp_at(cl).x()) && std::isfinite(comp_at(cr).x()))
      from.x() = 0.5 * (comp_at(cl).x() + comp_at(cr).x());
  } else {
    // An eye area: its own eye corners onto the portrait's (translation and scale).
    int inner = -1, outer = -1;
    for (int i : cat.points) {
      if (L.points[i].name.find("inner_corner") != std::string::npos) inner = i;
      if (L.points[i].name.find("outer_corner") != std::string::npos) outer = i;
    }
    if (inner < 0 || outer < 0) return at_centroid(portrait, cat, centre);
    from = 0.5 * (comp_at(inner) + comp_at(outer));
    to = 0.5 * (at(portrait, inner) + at(portrait, outer));
    s = (at(portrait, inner) - at(portrait, outer)).norm() / std::max(1e-9, (comp_at(inner) - comp_at(outer)).norm());
  }
  Eigen::RowVectorXd out = portrait;
  for (size_t j = 0; j < cat.points.size(); ++j)
    out.segment<2>(2 * cat.points[j]) = (s * (at(comp, static_cast<int>(j)) - from) + to).transpose();
  // Never over the nose: the upper lip's centre stays at least half the reference's gap below
  // the nose base's centre (a sneer's frames had their nose raised too; the portrait's is not).
  const int lip = find("lip_outer_upper_4"), base = find("nose_base_2");
  if (mouth && lip >= 0 && base >= 0 && std::isfinite(comp_at(lip).x())) {
    const double min_gap = 0.5 * s * (reference(2 * base + 1) - reference(2 * lip + 1));
    const double gap = out(2 * base + 1) - out(2 * lip + 1);
    if (gap < min_gap)
      for (int i : cat.points) out(2 * i + 1) -= min_gap - gap;
  }
  return out;
}

std::string ComponentLibrary::serialize() const {
  BinaryWriter w;
  w.u32(kFormat);
  w.u64(categories.size());
  for (const auto& c : categories) {
    w.str(c.name);
    w.strings(c.regions);
    w.ints(c.points);
    w.matrix(c.centres);
    w.ints(c.counts);
  }
  return w.bytes();
}

ComponentLibrary ComponentLibrary::deserialize(const std::string& bytes) {
  BinaryReader r(bytes, "component library");
  if (r.u32() != kFormat) r.fail("unknown format (rebuild the database with mien build-db)");
  ComponentLibrary lib;
  const uint64_t n = r.u64();
  if (n > 1000) r.fail("too many categories");
  for (uint64_t i = 0; i < n; ++i) {
    ComponentCategory c;
    c.name = r.str();
    c.regions = r.strings();
    c.points = r.ints();
    c.centres = r.matrix();
    c.counts = r.ints();
    if (c.centres.cols() != static_cast<Eigen::Index>(2 * c.points.size()) ||
        static_cast<Eigen::Index>(c.counts.size()) != c.centres.rows() || c.points.empty())
      r.fail("category " + c.name + " has inconsistent sizes");
    for (int p : c.points)
      if (p < 0) r.fail("category " + c.name + " has a negative point index");
    lib.categories.push_back(std::move(c));
  }
  if (!r.done()) r.fail("trailing bytes");
  return lib;
}

}  // namespace mien
