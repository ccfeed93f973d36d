// Tests of the portrait drawing: feature strokes, silhouettes, detail strokes, SVG.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "mien/core/errors.h"
#include "mien/draw/draw.h"
#include "mien/io/file.h"
#include "mien/io/layout.h"

namespace mien {
namespace {

Layout shipped_portrait_layout() { return read_layout(default_layout_dir() + "/portrait.csv"); }

// A synthetic portrait for the shipped layout: each curve a noisy ellipse or arc, placed apart.
Eigen::RowVectorXd synthetic_portrait(const Layout& L, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.05, 0.05);
  Eigen::RowVectorXd p(2 * L.size());
  std::string curve;
  int start = 0, count = 0, c = -1;
  for (int i = 0; i < L.size(); ++i) {
    if (L.points[i].curve != curve) {
      curve = L.points[i].curve;
      start = i;
      count = 0;
      for (int j = i; j < L.size() && L.points[j].curve == curve; ++j) ++count;
      ++c;
    }
    const double t = static_cast<double>(i - start) / (L.points[i].closed ? count : count - 1);
    const double cx = -4.0 + 2.5 * (c % 4), cy = 3.0 - 3.0 * (c / 4);
    if (L.points[i].closed) {
      p(2 * i) = cx + 1.2 * std::cos(2 * M_PI * t) + jitter(rng);
      p(2 * i + 1) = cy + 0.5 * std::sin(2 * M_PI * t) + jitter(rng);
    } else {
      p(2 * i) = cx - 1.0 + 2.0 * t + jitter(rng);
      p(2 * i + 1) = cy - 0.4 * std::sin(M_PI * t) + jitter(rng);
    }
  }
  return p;
}

double distance_to_polyline(const Eigen::Vector2d& q, const Stroke& s) {
  double best = 1e300;
  const size_t n = s.points.size();
  for (size_t i = 0; i + 1 < n + (s.closed ? 1 : 0); ++i) {
    const Eigen::Vector2d a = s.points[i], b = s.points[(i + 1) % n], d = b - a;
    const double t = d.squaredNorm() > 0 ? std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * d - q).norm());
  }
  return best;
}

TEST(DrawTest, CatmullRomPassesThroughControlPoints) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3, 3);
  for (bool closed : {false, true}) {
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i < 7; ++i) pts.emplace_back(u(rng), u(rng));
    const auto c = catmull_rom(pts, closed, 6);
    EXPECT_EQ(c.size(), closed ? 7u * 6 : 6u * 6 + 1);
    for (size_t i = 0; i < pts.size(); ++i) EXPECT_NEAR((c[6 * i] - pts[i]).norm(), 0.0, 1e-12);
  }
}

TEST(DrawTest, FeatureStrokesFollowTheirControlPoints) {
  const Layout L = shipped_portrait_layout();
  const Eigen::RowVectorXd p = synthetic_portrait(L, 42);
  FeatureOptions opt;
  opt.nose_bridge = true;
  const std::vector<Stroke> strokes = feature_strokes(p, L, opt);
  std::map<std::string, const Stroke*> by_name;
  for (const Stroke& s : strokes) by_name[s.name] = &s;
  for (int i = 0; i < L.size(); ++i) {
    ASSERT_TRUE(by_name.count(L.points[i].curve)) << L.points[i].curve;
    const Stroke& s = *by_name[L.points[i].curve];
    EXPECT_EQ(s.closed, L.points[i].closed) << s.name;
    EXPECT_LT(distance_to_polyline(Eigen::Vector2d(p(2 * i), p(2 * i + 1)), s), 1e-9) << L.points[i].name;
  }
  for (const Stroke& s : strokes) {
    ASSERT_EQ(s.points.size(), s.widths.size());
    EXPECT_EQ(s.kind, "feature");
    const auto [lo, hi] = std::minmax_element(s.widths.begin(), s.widths.end());
    EXPECT_GT(*lo, 0.0) << s.name;
    if (s.name.rfind("iris", 0) != 0) {
      EXPECT_GT(*hi, 1.3 * *lo) << s.name << " widths do not vary";
    }
    if (s.name.rfind("brow", 0) == 0) {
      EXPECT_TRUE(s.filled);
    }
    if (s.name.rfind("eye", 0) == 0 || s.name.rfind("lip", 0) == 0) {
      EXPECT_FALSE(s.filled);
    }
  }
  // Without the option the midline of the nose is left to the side lines.
  for (const Stroke& s : feature_strokes(p, L)) EXPECT_NE(s.name, "nose_bridge");
}

TEST(DrawTest, EyeLidsAreHeavierAboveThanBelow) {
  const Layout L = shipped_portrait_layout();
  const Eigen::RowVectorXd p = synthetic_portrait(L, 3);
  for (const Stroke& s : feature_strokes(p, L)) {
    if (s.name.rfind("eye", 0) != 0) continue;
    size_t top = 0, bottom = 0;
    for (size_t i = 0; i < s.points.size(); ++i) {
      if (s.points[i].y() > s.points[top].y()) top = i;
      if (s.points[i].y() < s.points[bottom].y()) bottom = i;
    }
    EXPECT_GT(s.widths[top], 2.0 * s.widths[bottom]) << s.name;
  }
}

TEST(DrawTest, IrisLiesInsideTheEyeAndVanishesWhenTheEyeCloses) {
  const Layout L = shipped_portrait_layout();
  Eigen::RowVectorXd p = synthetic_portrait(L, 5);
  auto count_irises = [&](const Eigen::RowVectorXd& q) {
    int n = 0;
    for (const Stroke& s : feature_strokes(q, L)) n += s.name.rfind("iris", 0) == 0;
    return n;
  };
  EXPECT_EQ(count_irises(p), 2);
  // Each iris point lies inside (or on) its eye's outline: winding number test.
  const std::vector<Stroke> strokes = feature_strokes(p, L);
  for (const Stroke& iris : strokes) {
    if (iris.name.rfind("iris", 0) != 0) continue;
    const std::string eye = "eye" + iris.name.substr(4);
    const Stroke* outline = nullptr;
    for (const Stroke& s : strokes) outline = s.name == eye ? &s : outline;
    ASSERT_NE(outline, nullptr) << eye;
    for (const Eigen::Vector2d& q : iris.points) {
      double winding = 0;
      const auto& e = outline->points;
      for (size_t k = 0; k < e.size(); ++k) {
        const Eigen::Vector2d a = e[k] - q, b = e[(k + 1) % e.size()] - q;
        winding += std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
      }
      EXPECT_TRUE(std::abs(winding) > M_PI || distance_to_polyline(q, *outline) < 1e-9) << iris.name;
    }
  }
  // Close both eyes: every eye point onto its curve's mean height.
  const Eigen::RowVectorXd open = p;
  for (int i = 0; i < L.size(); ++i) {
    if (L.points[i].curve.rfind("eye", 0) != 0) continue;
    double y = 0;
    int n = 0;
    for (int j = 0; j < L.size(); ++j)
      if (L.points[j].curve == L.points[i].curve) y += open(2 * j + 1), ++n;
    p(2 * i + 1) = y / n;
  }
  EXPECT_EQ(count_irises(p), 0);
}

TEST(DrawTest, FeatureStrokesRejectAWrongSize) {
  const Layout L = shipped_portrait_layout();
  EXPECT_THROW(feature_strokes(Eigen::RowVectorXd::Zero(10), L), InvalidInput);
}

// Balanced-tag check of an XML document (no DTD, no CDATA): every <a> closes in order.
bool balanced_xml(const std::string& s) {
  std::vector<std::string> stack;
  size_t i = 0;
  while ((i = s.find('<', i)) != std::string::npos) {
    const size_t j = s.find('>', i);
    if (j == std::string::npos) return false;
    std::string tag = s.substr(i + 1, j - i - 1);
    i = j + 1;
    if (tag.empty()) return false;
    if (tag[0] == '?' || tag[0] == '!') continue;
    if (tag.back() == '/') continue;
    if (tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) return false;
      stack.pop_back();
    } else {
      stack.push_back(tag.substr(0, tag.find_first_of(" \t\n")));
    }
  }
  return stack.empty();
}

TEST(DrawTest, SvgIsWellFormedAndWrittenAtomically) {
  const Layout L = shipped_portrait_layout();
  const Eigen::RowVectorXd p = synthetic_portrait(L, 11);
  Drawing d;
  d.strokes = feature_strokes(p, L);
  d.bounds = stroke_bounds(d.strokes);
  SvgOptions opt;
  opt.control_points = p;
  const std::string svg = svg_of(d, opt);
  EXPECT_TRUE(balanced_xml(svg));
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  // One path per stroke outline, plus one per filled interior, plus a dot per control point.
  size_t paths = 0, circles = 0, filled = 0;
  for (size_t k = 0; (k = svg.find("<path", k)) != std::string::npos; ++k) ++paths;
  for (size_t k = 0; (k = svg.find("<circle", k)) != std::string::npos; ++k) ++circles;
  for (const Stroke& s : d.strokes) filled += s.filled;
  EXPECT_EQ(paths, d.strokes.size() + filled);
  EXPECT_EQ(circles, static_cast<size_t>(L.size()));
  // Every coordinate lies inside the view box.
  const std::regex vb("viewBox=\"0 0 ([0-9]+) ([0-9]+)\"");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(svg, m, vb));
  const double W = std::stod(m[1]), H = std::stod(m[2]);
  const std::regex pt("[ML]([-0-9.]+) ([-0-9.]+)");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), pt); it != std::sregex_iterator(); ++it) {
    const double x = std::stod((*it)[1]), y = std::stod((*it)[2]);
    EXPECT_TRUE(x >= 0 && x <= W && y >= 0 && y <= H) << x << " " << y;
  }

  const std::string path = (std::filesystem::temp_directory_path() / "mien_draw_test.svg").string();
  write_svg(path, d, opt);
  EXPECT_EQ(read_file(path), svg);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  std::filesystem::remove(path);
  EXPECT_THROW(write_svg("/nonexistent-dir/x.svg", d, opt), IoError);
}

}  // namespace
}  // namespace mien
