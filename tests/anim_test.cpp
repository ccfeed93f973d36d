// Keys and interpolation: key values are hit, cubic segments never leave their keys' range
// (brute-force sampling of many random timelines), C¹ at the keys, modes per key, sampling.
#include <random>

#include "helpers.h"
#include "mien/anim/anim.h"
#include "mien/core/errors.h"

namespace mien {
namespace {

std::vector<Key> random_keys(std::mt19937& rng, int n, int dims) {
  std::uniform_real_distribution<double> u(0, 1), gap(0.05, 1.5);
  std::bernoulli_distribution extreme(0.3);
  std::vector<Key> keys;
  double t = u(rng);
  for (int k = 0; k < n; ++k) {
    Key key;
    key.time = t;
    key.weights.resize(dims);
    for (int d = 0; d < dims; ++d) key.weights(d) = extreme(rng) ? std::round(u(rng)) : u(rng);
    keys.push_back(key);
    t += gap(rng);
  }
  return keys;
}

Key key(double t, Eigen::VectorXd w, Interp m = Interp::Cubic) {
  Key k;
  k.time = t;
  k.weights = std::move(w);
  k.interp = m;
  return k;
}

// Catmull–Rom, the usual non-monotone spline, to show the data makes overshoot possible.
double catmull_rom(const std::vector<Key>& k, size_t i, int d, double s) {
  auto y = [&](long j) { return k[std::clamp<long>(j, 0, long(k.size()) - 1)].weights(d); };
  const double p0 = y(long(i) - 1), p1 = y(i), p2 = y(i + 1), p3 = y(i + 2);
  return 0.5 * (2 * p1 + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s * s + (-p0 + 3 * p1 - 3 * p2 + p3) * s * s * s);
}

TEST(AnimTest, CubicNeverLeavesItsKeysRange) {
  std::mt19937 rng(42);
  int overshooting_catmull = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const auto keys = random_keys(rng, 2 + trial % 7, 3);
    for (size_t i = 0; i + 1 < keys.size(); ++i)
      for (int d = 0; d < 3; ++d) {
        const double y0 = keys[i].weights(d), y1 = keys[i + 1].weights(d);
        const double lo = std::min(y0, y1), hi = std::max(y0, y1);
        double prev = y0;
        for (int j = 0; j <= 400; ++j) {
          const double s = j / 400.0;
          const double v = evaluate(keys, keys[i].time + s * (keys[i + 1].time - keys[i].time))(d);
          ASSERT_GE(v, lo - 1e-12) << "trial " << trial << " segment " << i;
          ASSERT_LE(v, hi + 1e-12) << "trial " << trial << " segment " << i;
          // Monotone within the segment, in the direction of its keys.
          if (y1 >= y0) ASSERT_GE(v, prev - 1e-12);
          else ASSERT_LE(v, prev + 1e-12);
          prev = v;
          const double c = catmull_rom(keys, i, d, s);
          if (c < -1e-6 || c > 1 + 1e-6) ++overshooting_catmull;
        }
      }
  }
  EXPECT_GT(overshooting_catmull, 0) << "the data should make an ordinary spline overshoot";
}

TEST(AnimTest, HitsKeysAndIsSmooth) {
  std::mt19937 rng(7);
  const auto keys = random_keys(rng, 6, 4);
  for (const Key& k : keys) EXPECT_LT((evaluate(keys, k.time) - k.weights).cwiseAbs().maxCoeff(), 1e-12);
  // C¹ at interior keys: one-sided difference quotients agree.
  for (size_t i = 1; i + 1 < keys.size(); ++i) {
    const double e = 1e-6, t = keys[i].time;
    const Eigen::VectorXd left = (evaluate(keys, t) - evaluate(keys, t - e)) / e;
    const Eigen::VectorXd right = (evaluate(keys, t + e) - evaluate(keys, t)) / e;
    EXPECT_LT((left - right).cwiseAbs().maxCoeff(), 1e-3) << "key " << i;
  }
  // Outside the keys the end poses hold.
  EXPECT_EQ(evaluate(keys, 0.0), keys.front().weights);
  EXPECT_EQ(evaluate(keys, keys.back().time + 10), keys.back().weights);
}

TEST(AnimTest, ReproducesLinesAndHoldsFlats) {
  std::vector<Key> keys(4);
  for (int k = 0; k < 4; ++k) {
    keys[k].time = 0.3 * k * k + k;  // uneven spacing
    keys[k].weights = Eigen::Vector2d(0.1 + 0.05 * keys[k].time, 0.6);
  }
  for (double t = 0; t <= keys.back().time; t += 0.01) {
    const Eigen::VectorXd w = evaluate(keys, t);
    EXPECT_NEAR(w(0), 0.1 + 0.05 * t, 1e-12);
    EXPECT_NEAR(w(1), 0.6, 1e-12);
  }
}

TEST(AnimTest, LinearAndStepPerKey) {
  std::vector<Key> keys(3);
  keys[0] = key(0.0, Eigen::Vector2d(0, 1), Interp::Linear);
  keys[1] = key(1.0, Eigen::Vector2d(1, 0), Interp::Step);
  keys[2] = key(2.0, Eigen::Vector2d(0.5, 0.5));
  EXPECT_NEAR(evaluate(keys, 0.25)(0), 0.25, 1e-12);
  EXPECT_NEAR(evaluate(keys, 0.25)(1), 0.75, 1e-12);
  EXPECT_EQ(evaluate(keys, 1.5), keys[1].weights);
  EXPECT_EQ(evaluate(keys, 1.999), keys[1].weights);
  EXPECT_EQ(evaluate(keys, 2.0), keys[2].weights);
  EXPECT_EQ(parse_interp(interp_name(Interp::Step)), Interp::Step);
  EXPECT_THROW(parse_interp("bezier"), InvalidInput);
}

TEST(AnimTest, SampleAtFrameRates) {
  std::mt19937 rng(3);
  auto keys = random_keys(rng, 4, 2);
  keys[0].time = keys[1].time / 2;  // off the frame grid
  for (double fps : {24.0, 30.0, 60.0}) {
    const Eigen::VectorXd t = sample_times(keys, fps);
    const Eigen::MatrixXd W = sample(keys, fps);
    ASSERT_EQ(W.rows(), t.size());
    EXPECT_EQ(t(0), 0.0);
    EXPECT_GE(t(t.size() - 1), keys.back().time - 1e-9);
    EXPECT_LT(t(t.size() - 2), keys.back().time);
    for (Eigen::Index f = 0; f < t.size(); ++f) {
      EXPECT_NEAR(t(f), f / fps, 1e-12);
      EXPECT_LT((W.row(f).transpose() - evaluate(keys, t(f))).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
  // Keys on frames: 0..1 s at 30 fps is 31 frames, the last one the last key.
  std::vector<Key> two = {key(0.0, Eigen::Vector2d(0, 0)), key(1.0, Eigen::Vector2d(1, 1))};
  EXPECT_EQ(sample(two, 30).rows(), 31);
  EXPECT_EQ(sample(two, 30).row(30), Eigen::RowVector2d(1, 1));
  EXPECT_EQ(sample({two[0]}, 30).rows(), 1);  // one pose: one frame
}

TEST(AnimTest, BadKeysNameTheKey) {
  auto message = [](const std::vector<Key>& keys) {
    try {
      check_keys(keys);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  std::vector<Key> ok = {key(0.0, Eigen::Vector2d(0, 0.5)), key(1.0, Eigen::Vector2d(1, 0))};
  EXPECT_EQ(message(ok), "accepted");
  EXPECT_NE(message({}).find("no keys"), std::string::npos);
  auto k = ok;
  k[1].time = 0;
  EXPECT_NE(message(k).find("key 1"), std::string::npos) << message(k);
  EXPECT_NE(message(k).find("out of order"), std::string::npos);
  k = ok;
  k[1].weights(1) = std::nan("");
  EXPECT_NE(message(k).find("key 1"), std::string::npos);
  k = ok;
  k[0].weights(0) = 1.5;
  EXPECT_NE(message(k).find("key 0"), std::string::npos);
  EXPECT_NE(message(k).find("outside"), std::string::npos);
  k = ok;
  k[1].weights = Eigen::Vector3d(0, 0, 0);
  EXPECT_NE(message(k).find("key 1"), std::string::npos);
  k = ok;
  k[0].time = -1;
  EXPECT_NE(message(k).find("negative"), std::string::npos);
}

TEST(AnimTest, InsertKeepsOrderAndReplaces) {
  std::vector<Key> keys;
  EXPECT_EQ(insert_key(keys, key(1.0, Eigen::Vector2d(0, 0))), 0);
  EXPECT_EQ(insert_key(keys, key(0.5, Eigen::Vector2d(0, 0))), 0);
  EXPECT_EQ(insert_key(keys, key(2.0, Eigen::Vector2d(0, 0))), 2);
  EXPECT_EQ(insert_key(keys, key(1.0, Eigen::Vector2d(1, 1))), 1);  // replaces
  ASSERT_EQ(keys.size(), 3u);
  EXPECT_EQ(keys[1].weights, Eigen::Vector2d(1, 1));
  EXPECT_EQ(key_at(keys, 2.0), 2);
  EXPECT_EQ(key_at(keys, 1.5), -1);
}

}  // namespace
}  // namespace mien
