#include "mien/anim/anim.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "mien/core/errors.h"

namespace mien {

const char* interp_name(Interp m) {
  switch (m) {
    case Interp::Linear: return "linear";
    case Interp::Step: return "step";
    default: return "cubic";
  }
}

Interp parse_interp(const std::string& s) {
  if (s == "cubic") return Interp::Cubic;
  if (s == "linear") return Interp::Linear;
  if (s == "step") return Interp::Step;
  throw InvalidInput("interpolation '" + s + "' is not one of cubic, linear, step");
}

bool operator==(const Key& a, const Key& b) {
  return a.time == b.time && a.interp == b.interp && a.pins == b.pins && a.weights.size() == b.weights.size() &&
         a.weights == b.weights && a.portrait.size() == b.portrait.size() && a.portrait == b.portrait;
}

namespace {

std::string key_label(const std::vector<Key>& keys, size_t i) {
  std::ostringstream o;
  o << "key " << i << " (t=" << keys[i].time << ")";
  return o.str();
}

// Fritsch–Butland tangents for every weight at once: K×D.
Eigen::MatrixXd tangents(const std::vector<Key>& keys) {
  const Eigen::Index K = static_cast<Eigen::Index>(keys.size()), D = keys[0].weights.size();
  Eigen::VectorXd t(K);
  Eigen::MatrixXd Y(K, D);
  for (Eigen::Index k = 0; k < K; ++k) {
    t(k) = keys[k].time;
    Y.row(k) = keys[k].weights.transpose();
  }
  Eigen::MatrixXd M(K, D);
  for (Eigen::Index d = 0; d < D; ++d) M.col(d) = monotone_tangents(t, Y.col(d));
  return M;
}

double hermite(double y0, double y1, double m0, double m1, double h, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * m1;
}

// The weights at t, given the tangents.
Eigen::VectorXd eval_with(const std::vector<Key>& keys, const Eigen::MatrixXd& M, double t) {
  if (t <= keys.front().time) return keys.front().weights;
  if (t >= keys.back().time) return keys.back().weights;
  // The segment [i, i+1) holding t.
  const auto it = std::upper_bound(keys.begin(), keys.end(), t, [](double x, const Key& k) { return x < k.time; });
  const size_t i = static_cast<size_t>(it - keys.begin()) - 1;
  const Key &a = keys[i], &b = keys[i + 1];
  const double h = b.time - a.time, s = (t - a.time) / h;
  switch (a.interp) {
    case Interp::Step: return a.weights;
    case Interp::Linear: return (1 - s) * a.weights + s * b.weights;
    default: {
      Eigen::VectorXd w(a.weights.size());
      for (Eigen::Index d = 0; d < w.size(); ++d)
        w(d) = hermite(a.weights(d), b.weights(d), M(i, d), M(i + 1, d), h, s);
      return w;
    }
  }
}

}  // namespace

void check_keys(const std::vector<Key>& keys, double lo, double hi) {
  if (keys.empty()) throw InvalidInput("no keys: an animation needs at least one");
  const Eigen::Index D = keys[0].weights.size();
  if (D == 0) throw InvalidInput(key_label(keys, 0) + " has no weights");
  for (size_t i = 0; i < keys.size(); ++i) {
    const Key& k = keys[i];
    if (!std::isfinite(k.time)) throw InvalidInput("key " + std::to_string(i) + ": time is not a finite number");
    if (k.time < 0) throw InvalidInput(key_label(keys, i) + ": time is negative");
    if (i > 0 && !(k.time > keys[i - 1].time))
      throw InvalidInput(key_label(keys, i) + ": times out of order (the previous key is at t=" +
                         std::to_string(keys[i - 1].time) + ")");
    if (k.weights.size() != D)
      throw InvalidInput(key_label(keys, i) + " has " + std::to_string(k.weights.size()) + " weights, key 0 has " +
                         std::to_string(D));
    for (Eigen::Index d = 0; d < D; ++d) {
      if (!std::isfinite(k.weights(d)))
        throw InvalidInput(key_label(keys, i) + ": weight " + std::to_string(d) + " is not a finite number");
      if (k.weights(d) < lo || k.weights(d) > hi)
        throw InvalidInput(key_label(keys, i) + ": weight " + std::to_string(d) + " = " + std::to_string(k.weights(d)) +
                           " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
  }
}

Eigen::VectorXd monotone_tangents(const Eigen::VectorXd& t, const Eigen::VectorXd& y) {
  const Eigen::Index n = t.size();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(n);
  if (n < 2) return m;
  Eigen::VectorXd h(n - 1), d(n - 1);
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    h(k) = t(k + 1) - t(k);
    d(k) = (y(k + 1) - y(k)) / h(k);
  }
  if (n == 2) return Eigen::VectorXd::Constant(2, d(0));  // a straight line
  for (Eigen::Index k = 1; k + 1 < n; ++k) {
    if (d(k - 1) * d(k) <= 0) continue;  // extremum or flat: 0 keeps it from overshooting
    const double w1 = 2 * h(k) + h(k - 1), w2 = h(k) + 2 * h(k - 1);
    m(k) = (w1 + w2) / (w1 / d(k - 1) + w2 / d(k));  // weighted harmonic mean, ≤ 3·min|d|
  }
  // Ends: the one-sided three-point estimate, limited as PCHIP does to stay monotone.
  auto end = [](double h0, double h1, double d0, double d1) {
    double e = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if (e * d0 <= 0) return 0.0;
    if (d0 * d1 < 0 && std::abs(e) > 3 * std::abs(d0)) return 3 * d0;
    return e;
  };
  m(0) = end(h(0), h(1), d(0), d(1));
  m(n - 1) = end(h(n - 2), h(n - 3 >= 0 ? n - 3 : 0), d(n - 2), d(n - 3 >= 0 ? n - 3 : 0));
  return m;
}

Eigen::VectorXd evaluate(const std::vector<Key>& keys, double t) {
  return eval_with(keys, tangents(keys), t);
}

Eigen::VectorXd sample_times(const std::vector<Key>& keys, double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) throw InvalidInput("fps must be a positive number");
  const double last = keys.empty() ? 0.0 : keys.back().time;
  const double frames = std::ceil(last * fps - 1e-9) + 1;  // checked as a double: no overflowing cast
  if (!(frames <= kMaxFrames)) {
    std::ostringstream m;
    m << "the animation would have " << frames << " frames (the last key at t=" << last << " s, " << fps
      << " fps); at most " << kMaxFrames;
    throw InvalidInput(m.str());
  }
  const Eigen::Index n = static_cast<Eigen::Index>(frames);
  Eigen::VectorXd t(n);
  for (Eigen::Index f = 0; f < n; ++f) t(f) = static_cast<double>(f) / fps;
  return t;
}

Eigen::MatrixXd sample(const std::vector<Key>& keys, double fps) {
  check_keys(keys, -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  const Eigen::VectorXd t = sample_times(keys, fps);
  const Eigen::MatrixXd M = tangents(keys);
  Eigen::MatrixXd W(t.size(), keys[0].weights.size());
  for (Eigen::Index f = 0; f < t.size(); ++f) W.row(f) = eval_with(keys, M, t(f)).transpose();
  return W;
}

int key_at(const std::vector<Key>& keys, double time, double tolerance) {
  for (size_t i = 0; i < keys.size(); ++i)
    if (std::abs(keys[i].time - time) <= tolerance) return static_cast<int>(i);
  return -1;
}

int insert_key(std::vector<Key>& keys, Key key, double tolerance) {
  const int at = key_at(keys, key.time, tolerance);
  if (at >= 0) {
    keys[at] = std::move(key);
    return at;
  }
  const auto it = std::upper_bound(keys.begin(), keys.end(), key.time, [](double x, const Key& k) { return x < k.time; });
  const auto at_index = it - keys.begin();  // before insert: it may reallocate
  keys.insert(it, std::move(key));
  return static_cast<int>(at_index);
}

}  // namespace mien
