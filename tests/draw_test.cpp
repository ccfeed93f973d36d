// Tests of the portrait drawing: feature strokes, silhouettes, detail strokes, SVG.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/draw/detail.h"
#include "mien/draw/draw.h"
#include "mien/draw/render.h"
#include "mien/draw/silhouette.h"
#include "mien/io/file.h"
#include "mien/io/layout.h"
#include "mien/io/obj.h"
#include "mien/mocap/frames.h"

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
    const bool fill_only = s.name.rfind("iris", 0) == 0 || s.name == "mouth";  // fills, thin rims
    if (!fill_only) {
      EXPECT_GT(*hi, 1.3 * *lo) << s.name << " widths do not vary";
    } else {
      EXPECT_TRUE(s.filled && s.closed) << s.name;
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

// A UV sphere (outward, counter-clockwise faces): `rings` latitude bands, `segs` longitudes.
struct TriMesh {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
};
TriMesh sphere(const Eigen::Vector3d& c, double r, int rings, int segs, double phase = 0.0) {
  TriMesh m;
  m.V.resize(2 + (rings - 1) * segs, 3);
  m.V.row(0) = (c + Eigen::Vector3d(0, r, 0)).transpose();
  m.V.row(1) = (c - Eigen::Vector3d(0, r, 0)).transpose();
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segs; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segs + phase;
      m.V.row(2 + (i - 1) * segs + j) =
          (c + r * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::cos(th), -std::sin(th) * std::sin(ph))).transpose();
    }
  auto id = [&](int i, int j) { return 2 + (i - 1) * segs + ((j % segs) + segs) % segs; };
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j < segs; ++j) {
    f.emplace_back(0, id(1, j + 1), id(1, j));
    f.emplace_back(1, id(rings - 1, j), id(rings - 1, j + 1));
    for (int i = 1; i + 1 < rings; ++i) {
      f.emplace_back(id(i, j), id(i, j + 1), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i + 1, j));
    }
  }
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  // The loops above wind clockwise seen from outside; store them counter-clockwise.
  for (size_t k = 0; k < f.size(); ++k) m.F.row(static_cast<Eigen::Index>(k)) << f[k](0), f[k](2), f[k](1);
  return m;
}

TEST(DrawTest, SphereMeshIsOutward) {
  const TriMesh m = sphere(Eigen::Vector3d(1, 2, 3), 2.0, 12, 24);
  const Eigen::MatrixXd N = vertex_normals(m.V, m.F);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d out = (m.V.row(i) - Eigen::RowVector3d(1, 2, 3)).normalized();
    EXPECT_GT(N.row(i).dot(out.transpose()), 0.95);
  }
}

TEST(DrawTest, SphereSilhouetteLiesAtItsRadius) {
  const Eigen::Vector3d c(1.0, -2.0, 0.5);
  const double r = 3.0;
  const TriMesh m = sphere(c, r, 40, 80, 0.123);
  for (bool interpolated : {true, false}) {
    SilhouetteOptions opt;
    opt.interpolated = interpolated;
    opt.smoothing = 0;
    const std::vector<Stroke> strokes = silhouette_strokes(m.V, m.F, opt);
    ASSERT_FALSE(strokes.empty());
    double length = 0;
    for (const Stroke& s : strokes) {
      EXPECT_EQ(s.kind, "silhouette");
      for (size_t i = 0; i < s.points.size(); ++i) {
        // Within the chord sag of the tessellation (π/40 per ring): 1 − cos(π/80) ≈ 0.08%.
        EXPECT_NEAR((s.points[i] - c.head<2>()).norm(), r, 0.01 * r) << interpolated;
        EXPECT_GT(s.widths[i], 0.0);
        if (i > 0) length += (s.points[i] - s.points[i - 1]).norm();
      }
      if (s.closed) length += (s.points.front() - s.points.back()).norm();
    }
    // The whole circle is drawn, once.
    EXPECT_NEAR(length, 2 * M_PI * r, 0.05 * 2 * M_PI * r) << interpolated;
  }
}

TEST(DrawTest, HiddenSilhouetteIsDropped) {
  // A big sphere in front (z = 5) half covers a small one behind it (z = −5).
  TriMesh front = sphere(Eigen::Vector3d(0, 0, 5), 2.0, 30, 60);
  const TriMesh back = sphere(Eigen::Vector3d(2.5, 0, -5), 1.5, 30, 60);
  TriMesh both;
  both.V.resize(front.V.rows() + back.V.rows(), 3);
  both.V << front.V, back.V;
  both.F.resize(front.F.rows() + back.F.rows(), 3);
  both.F << front.F, (back.F.array() + static_cast<int>(front.V.rows())).matrix();
  SilhouetteOptions opt;
  const std::vector<Stroke> seen = silhouette_strokes(both.V, both.F, opt);
  // The circles cross at x = 1.6: the back outline's arc with x < 1.6 (106.26°) is hidden.
  const double back_total = 2 * M_PI * 1.5, expected = back_total * (1 - 106.26 / 360);
  double back_visible = 0;
  for (const Stroke& s : seen)
    for (size_t i = 0; i < s.points.size(); ++i) {
      const Eigen::Vector2d q = s.points[i];
      // Nothing drawn inside the front sphere's disc except its own outline.
      EXPECT_FALSE(q.norm() < 2.0 - 0.05) << q.transpose();
      const bool on_back = std::abs((q - Eigen::Vector2d(2.5, 0)).norm() - 1.5) < 0.05;
      if (on_back && i > 0 && std::abs((s.points[i - 1] - Eigen::Vector2d(2.5, 0)).norm() - 1.5) < 0.05)
        back_visible += (q - s.points[i - 1]).norm();
    }
  EXPECT_NEAR(back_visible, expected, 0.05 * back_total);
  opt.visibility = false;
  double all = 0;
  for (const Stroke& s : silhouette_strokes(both.V, both.F, opt))
    for (size_t i = 1; i < s.points.size(); ++i) all += (s.points[i] - s.points[i - 1]).norm();
  EXPECT_GT(all, 2 * M_PI * (2.0 + 1.5) * 0.95);
}

TEST(DrawTest, LevelLineIsTheIsophoteCircle) {
  // n·z = c on a sphere is the circle of radius r·sqrt(1 − c²) in the frontal projection.
  const Eigen::Vector3d c(3.0, 1.0, 0.0);
  const double r = 2.0, level = 0.6;
  const TriMesh m = sphere(c, r, 60, 120, 0.05);
  SilhouetteOptions opt;
  opt.smoothing = 0;
  LevelLine line;
  line.level = level;
  opt.lines.push_back(line);
  double n_lines = 0;
  for (const Stroke& s : silhouette_strokes(m.V, m.F, opt)) {
    if (s.kind != "nose") continue;
    ++n_lines;
    for (const auto& q : s.points) EXPECT_NEAR((q - c.head<2>()).norm(), r * std::sqrt(1 - level * level), 0.01 * r);
  }
  EXPECT_GE(n_lines, 1);
  // Rising::Up keeps the lower half only (n·z grows upward there); TowardMidline (x = 0) the
  // half away from x = 0, where n·z grows toward the midline.
  for (auto rising : {LevelLine::Rising::Up, LevelLine::Rising::TowardMidline}) {
    opt.lines[0].rising = rising;
    int kept = 0;
    for (const Stroke& s : silhouette_strokes(m.V, m.F, opt)) {
      if (s.kind != "nose") continue;
      for (const auto& q : s.points) {
        ++kept;
        if (rising == LevelLine::Rising::Up)
          EXPECT_LT(q.y(), c.y() + 0.05) << q.transpose();
        else
          EXPECT_GT(q.x(), c.x() - 0.05) << q.transpose();
      }
    }
    EXPECT_GT(kept, 20);
  }
}

TEST(DrawTest, RenderFrontalSeesTheNearestSurface) {
  const TriMesh a = sphere(Eigen::Vector3d(0, 0, 0), 1.0, 20, 40);
  const FrontalImage im = render_frontal(a.V, a.F, Eigen::AlignedBox2d(Eigen::Vector2d(-2, -2), Eigen::Vector2d(2, 2)), 0.05);
  EXPECT_EQ(im.width, 80);
  EXPECT_EQ(im.height, 80);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const Eigen::Vector2d q = im.to_portrait(x, y);
      const double rho = q.norm();
      const float z = im.depth[im.index(x, y)];
      if (rho < 0.95) {
        // The front hemisphere z = sqrt(1 − ρ²), within the facets' sag.
        EXPECT_NEAR(z, std::sqrt(1 - rho * rho), 0.03);
        EXPECT_GE(im.face[im.index(x, y)], 0);
      } else if (rho > 1.05) {
        EXPECT_TRUE(std::isinf(z) && z < 0);
        EXPECT_EQ(im.face[im.index(x, y)], -1);
      }
    }
}

// A height field z = f(x, y) over [−3, 3]², n×n vertices, counter-clockwise seen from +z.
template <class Fn>
TriMesh height_field(int n, Fn f) {
  TriMesh m;
  m.V.resize(n * n, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = -3 + 6.0 * j / (n - 1), y = -3 + 6.0 * i / (n - 1);
      m.V.row(i * n + j) << x, y, f(x, y);
    }
  m.F.resize(2 * (n - 1) * (n - 1), 3);
  int t = 0;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j, b = a + 1, c = a + n, d = c + 1;
      m.F.row(t++) << a, b, d;
      m.F.row(t++) << a, d, c;
    }
  return m;
}

TEST(DrawTest, StrongestDetailLineIsOnTheCrease) {
  // A horizontal crease z = −0.6·sqrt(y² + 0.01): the light from above lights its two sides
  // differently, so the image has one strong edge along y = 0.
  const TriMesh m = height_field(161, [](double, double y) { return -0.6 * std::sqrt(y * y + 0.01); });
  DetailOptions opt;
  opt.features = {Eigen::Vector2d(0, 0)};
  const std::vector<DetailCandidate> c = detail_candidates(m.V, m.F, opt);
  ASSERT_FALSE(c.empty());
  EXPECT_DOUBLE_EQ(c[0].importance, 1.0);
  for (size_t i = 1; i < c.size(); ++i) EXPECT_LE(c[i].importance, c[i - 1].importance);
  double xmin = 1e9, xmax = -1e9;
  for (const auto& q : c[0].stroke.points) {
    EXPECT_NEAR(q.y(), 0.0, 0.15) << q.transpose();
    xmin = std::min(xmin, q.x());
    xmax = std::max(xmax, q.x());
  }
  EXPECT_GT(xmax - xmin, 3.0);  // most of the crease's 6 cm, less the guard band at the outline
}

TEST(DrawTest, DetailStrokesGrowWithTheLevel) {
  // Bumps of random height and size (fixed seed): edges of many strengths and lengths.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-2.5, 2.5), amp(0.05, 0.6), size(0.2, 0.7);
  std::vector<Eigen::Vector4d> bumps;
  for (int k = 0; k < 14; ++k) bumps.emplace_back(u(rng), u(rng), amp(rng), size(rng));
  const TriMesh m = height_field(161, [&](double x, double y) {
    double z = 0;
    for (const auto& b : bumps)
      z += b(2) * std::exp(-((x - b(0)) * (x - b(0)) + (y - b(1)) * (y - b(1))) / (2 * b(3) * b(3)));
    return z;
  });
  DetailOptions opt;
  opt.features = {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)};
  EXPECT_TRUE(detail_strokes(m.V, m.F, 0.0, opt).empty());
  size_t previous = 0;
  std::vector<size_t> counts;
  for (double level : {0.1, 0.25, 0.5, 0.75, 1.0}) {
    const std::vector<Stroke> s = detail_strokes(m.V, m.F, level, opt);
    EXPECT_GE(s.size(), previous) << level;
    previous = s.size();
    counts.push_back(s.size());
    for (const Stroke& st : s) {
      EXPECT_EQ(st.kind, "detail");
      ASSERT_EQ(st.points.size(), st.widths.size());
      for (double w : st.widths) EXPECT_GT(w, 0.0);
    }
  }
  EXPECT_GE(counts.front(), 1u);
  EXPECT_GT(counts.back(), 2 * counts.front());
  EXPECT_THROW(detail_strokes(m.V, m.F, 1.5, opt), InvalidInput);
  EXPECT_THROW(detail_strokes(m.V, m.F, -0.1, opt), InvalidInput);
}

TEST(DrawTest, DrawPortraitCombinesFeaturesAndSilhouettes) {
  const Layout L = shipped_portrait_layout();
  const Eigen::RowVectorXd p = synthetic_portrait(L, 9);
  // A sphere behind the synthetic portrait stands in for the head.
  const TriMesh head = sphere(Eigen::Vector3d(0, -1, -2), 9.0, 40, 80);
  const Drawing features_only = draw_portrait(p, L, head.V, Eigen::MatrixXi());
  for (const Stroke& s : features_only.strokes) EXPECT_EQ(s.kind, "feature");
  DrawOptions opt;
  opt.neck = 100;  // keep the whole outline
  const Drawing d = draw_portrait(p, L, head.V, head.F, opt);
  size_t features = 0;
  double outline = 0;
  for (const Stroke& s : d.strokes) {
    features += s.kind == "feature";
    if (s.name == "silhouette")
      for (size_t i = 0; i < s.points.size(); ++i) {
        EXPECT_NEAR((s.points[i] - Eigen::Vector2d(0, -1)).norm(), 9.0, 0.1);
        if (i > 0) outline += (s.points[i] - s.points[i - 1]).norm();
      }
    for (size_t i = 0; i < s.points.size(); ++i) EXPECT_TRUE(d.bounds.contains(s.points[i]));
  }
  EXPECT_EQ(features, features_only.strokes.size());
  EXPECT_GT(outline, 0.9 * 2 * M_PI * 9.0);
  opt.detail = 2.0;
  EXPECT_THROW(draw_portrait(p, L, head.V, head.F, opt), InvalidInput);
}

TEST(DrawTest, SkinTrianglesPickTheSkinGroups) {
  const Mesh m = parse_obj(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
      "usemtl M_Face\nf 1 2 3 4\nusemtl M_BackHead\nf 2 5 3\nusemtl M_Teeth\nf 1 2 5\n",
      "skin.obj");
  const Eigen::MatrixXi F = skin_triangles(m);
  ASSERT_EQ(F.rows(), 3);  // the quad fanned into two, plus the back-of-head triangle
  EXPECT_EQ(F.maxCoeff(), 4);
  for (Eigen::Index r = 0; r < F.rows(); ++r) EXPECT_FALSE(F(r, 0) == 0 && F(r, 1) == 1 && F(r, 2) == 4);
  const Mesh plain = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "plain.obj");
  EXPECT_EQ(skin_triangles(plain).rows(), 1);
}

// On the real face kit: the outline encloses the features, the nose has a side line on each
// side, and the chin line drops when the jaw opens, about as far as the lower lip does.
TEST(DrawTest, RealFaceOutlineFollowsTheExpression) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const Layout& L = test::default_portrait();
  const Eigen::MatrixXi F = skin_triangles(kit.neutral());
  struct Seen {
    double chin = 1e9, lip = 1e9;
  };
  auto look = [&](const Eigen::MatrixXd& V) {
    const Eigen::RowVectorXd p = portrait_of(V, L);
    const Drawing d = draw_portrait(p, L, V, F);
    Seen seen;
    double fx0 = 1e9, fx1 = -1e9, sx0 = 1e9, sx1 = -1e9;
    int nose_left = 0, nose_right = 0;
    for (int i = 0; i < L.size(); ++i) {
      fx0 = std::min(fx0, p(2 * i));
      fx1 = std::max(fx1, p(2 * i));
      if (L.points[i].region.find("lip") != std::string::npos) seen.lip = std::min(seen.lip, p(2 * i + 1));
    }
    for (const Stroke& s : d.strokes) {
      for (const auto& q : s.points) {
        EXPECT_TRUE(q.allFinite());
        if (s.name == "silhouette") sx0 = std::min(sx0, q.x()), sx1 = std::max(sx1, q.x());
        if (s.name == "jaw" && std::abs(q.x()) < 0.5) seen.chin = std::min(seen.chin, q.y());
      }
      if (s.name == "nose_side") (s.points[0].x() < 0 ? nose_right : nose_left)++;
    }
    EXPECT_LT(sx0, fx0 - 1.0);
    EXPECT_GT(sx1, fx1 + 1.0);
    EXPECT_GE(nose_left, 1);
    EXPECT_GE(nose_right, 1);
    EXPECT_LT(seen.chin, seen.lip - 1.0);  // the chin line is below the mouth
    return seen;
  };
  const Seen rest = look(kit.neutral().V);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(kit.num_expressions());
  const int jaw = kit.expression_index("jawOpen");
  ASSERT_GE(jaw, 0);
  w(jaw) = 1.0;
  const Seen open = look(kit.pose(kit.neutral().V, w));
  const double lip_drop = rest.lip - open.lip, chin_drop = rest.chin - open.chin;
  RecordProperty("lip_drop_cm", std::to_string(lip_drop));
  RecordProperty("chin_drop_cm", std::to_string(chin_drop));
  EXPECT_GT(lip_drop, 1.0);
  EXPECT_GT(chin_drop, 0.6 * lip_drop) << "chin " << rest.chin << " -> " << open.chin;
  EXPECT_LT(chin_drop, 1.4 * lip_drop) << "chin " << rest.chin << " -> " << open.chin;
}

}  // namespace
}  // namespace mien
