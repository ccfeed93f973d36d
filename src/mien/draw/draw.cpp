#include "mien/draw/draw.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "mien/core/errors.h"
#include "mien/draw/detail.h"
#include "mien/draw/silhouette.h"
#include "mien/io/file.h"

namespace mien {
namespace {

using Vec2 = Eigen::Vector2d;
constexpr double kPi = 3.14159265358979323846;

// One point of a centripetal Catmull-Rom span (Barry-Goldman), t in [t1, t2].
Vec2 cr_point(const Vec2& p0, const Vec2& p1, const Vec2& p2, const Vec2& p3, double t0, double t1,
              double t2, double t3, double t) {
  auto lerp = [](const Vec2& a, const Vec2& b, double ta, double tb, double tt) -> Vec2 {
    return tb - ta < 1e-12 ? a : Vec2(((tb - tt) * a + (tt - ta) * b) / (tb - ta));
  };
  const Vec2 a1 = lerp(p0, p1, t0, t1, t), a2 = lerp(p1, p2, t1, t2, t), a3 = lerp(p2, p3, t2, t3, t);
  const Vec2 b1 = lerp(a1, a2, t0, t2, t), b2 = lerp(a2, a3, t1, t3, t);
  return lerp(b1, b2, t1, t2, t);
}

// Arc-length parameter of every point, normalised to [0, 1].
std::vector<double> arc_param(const std::vector<Vec2>& p) {
  std::vector<double> s(p.size(), 0.0);
  for (size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
  const double L = s.empty() ? 0 : s.back();
  if (L > 0)
    for (double& v : s) v /= L;
  return s;
}

// Polygon ∩ convex polygon (Sutherland-Hodgman); `clip` counter-clockwise.
std::vector<Vec2> clip_convex(std::vector<Vec2> subject, const std::vector<Vec2>& clip) {
  auto cross = [](const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); };
  for (size_t i = 0; i < clip.size() && !subject.empty(); ++i) {
    const Vec2 a = clip[i], b = clip[(i + 1) % clip.size()], e = b - a;
    std::vector<Vec2> out;
    for (size_t j = 0; j < subject.size(); ++j) {
      const Vec2 p = subject[j], q = subject[(j + 1) % subject.size()];
      const double dp = cross(e, p - a), dq = cross(e, q - a);
      if (dp >= 0) out.push_back(p);
      if ((dp >= 0) != (dq >= 0)) out.push_back(p + (q - p) * (dp / (dp - dq)));
    }
    subject = std::move(out);
  }
  return subject;
}

double polygon_area(const std::vector<Vec2>& p) {
  double a = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const Vec2& u = p[i];
    const Vec2& v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * a;
}

// Width rule of a curve, from the sampled points (cm, before width_scale).
std::vector<double> curve_widths(const std::string& curve, const std::vector<Vec2>& p, bool closed) {
  Eigen::AlignedBox2d box;
  for (const Vec2& q : p) box.extend(q);
  const double h = std::max(box.sizes().y(), 1e-9), hw = std::max(0.5 * box.sizes().x(), 1e-9);
  const double cx = box.center().x();
  const std::vector<double> t = arc_param(p);
  std::vector<double> w(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    const double up = std::clamp((p[i].y() - box.min().y()) / h, 0.0, 1.0);  // 0 bottom, 1 top
    const double mid = std::clamp(1.0 - std::abs(p[i].x() - cx) / hw, 0.0, 1.0);  // 1 centre
    const double taper = std::max(0.0, std::sin(kPi * std::clamp(t[i], 0.0, 1.0)));
    if (curve.rfind("eye", 0) == 0)
      w[i] = 0.035 + 0.09 * std::pow(up, 1.5);  // heavy upper lid, light lower lid
    else if (curve.rfind("brow", 0) == 0)
      w[i] = 0.02 + 0.02 * up;
    else if (curve == "lip_inner")
      w[i] = 0.035 + 0.07 * std::pow(mid, 0.6);  // the mouth line, fading into the corners
    else if (curve.rfind("lip", 0) == 0)
      w[i] = 0.025 + 0.035 * std::pow(mid, 0.8);
    else if (curve == "nose_bridge")
      w[i] = 0.012 + 0.03 * std::pow(taper, 0.8);
    else if (!closed)
      w[i] = 0.018 + 0.07 * std::pow(taper, 0.8);
    else
      w[i] = 0.03 + 0.05 * up;
  }
  return w;
}

// A filled iris for an eye outline: a disc between the corners clipped by the lids.
bool iris_of(const std::vector<Vec2>& ctrl, const std::vector<Vec2>& outline, const std::string& name,
             double width_scale, Stroke& out) {
  size_t a = 0, b = 0;
  double best = -1;
  for (size_t i = 0; i < ctrl.size(); ++i)
    for (size_t j = i + 1; j < ctrl.size(); ++j)
      if ((ctrl[i] - ctrl[j]).squaredNorm() > best) best = (ctrl[i] - ctrl[j]).squaredNorm(), a = i, b = j;
  const double span = std::sqrt(best);
  if (span <= 0) return false;
  const Vec2 c = 0.5 * (ctrl[a] + ctrl[b]) + Vec2(0, 0.04 * span);
  const double r = 0.2 * span;
  std::vector<Vec2> disc(40);
  for (int k = 0; k < 40; ++k) disc[k] = c + r * Vec2(std::cos(2 * kPi * k / 40), std::sin(2 * kPi * k / 40));
  std::vector<Vec2> eye = outline;
  if (polygon_area(eye) < 0) std::reverse(eye.begin(), eye.end());
  std::vector<Vec2> iris = clip_convex(eye, disc);
  if (iris.size() < 3 || std::abs(polygon_area(iris)) < 0.02 * r * r) return false;
  out.points = std::move(iris);
  out.widths.assign(out.points.size(), 0.015 * width_scale);
  out.closed = true;
  out.filled = true;
  out.kind = "feature";
  out.name = name;
  return true;
}

}  // namespace

std::vector<Vec2> catmull_rom(const std::vector<Vec2>& pts, bool closed, int samples) {
  const int n = static_cast<int>(pts.size());
  if (samples < 1) throw InvalidInput("catmull_rom: samples must be at least 1");
  if (n < 2) return pts;
  auto at = [&](int i) -> Vec2 {
    if (closed) return pts[((i % n) + n) % n];
    if (i < 0) return 2 * pts[0] - pts[1];
    if (i >= n) return 2 * pts[n - 1] - pts[n - 2];
    return pts[i];
  };
  std::vector<Vec2> out;
  const int spans = closed ? n : n - 1;
  for (int s = 0; s < spans; ++s) {
    const Vec2 p0 = at(s - 1), p1 = at(s), p2 = at(s + 1), p3 = at(s + 2);
    const double t0 = 0, t1 = t0 + std::sqrt((p1 - p0).norm()), t2 = t1 + std::sqrt((p2 - p1).norm()),
                 t3 = t2 + std::sqrt((p3 - p2).norm());
    for (int k = 0; k < samples; ++k) {
      const double u = static_cast<double>(k) / samples;
      out.push_back(k == 0 ? p1 : cr_point(p0, p1, p2, p3, t0, t1, t2, t3, t1 + u * (t2 - t1)));
    }
  }
  if (!closed) out.push_back(pts[n - 1]);
  return out;
}

std::vector<Stroke> feature_strokes(const Eigen::RowVectorXd& portrait, const Layout& layout,
                                    const FeatureOptions& opt) {
  const int P = layout.size();
  if (portrait.size() != 2 * P)
    throw InvalidInput("feature_strokes: portrait has " + std::to_string(portrait.size()) +
                       " values; the layout of " + std::to_string(P) + " points needs " + std::to_string(2 * P));
  if (!portrait.allFinite()) throw InvalidInput("feature_strokes: portrait has non-finite values");
  std::vector<Stroke> strokes, irises;
  for (int i = 0; i < P;) {
    const std::string& curve = layout.points[i].curve;
    int j = i;
    std::vector<Vec2> ctrl;
    while (j < P && layout.points[j].curve == curve) {
      ctrl.emplace_back(portrait(2 * j), portrait(2 * j + 1));
      ++j;
    }
    const bool closed = layout.points[i].closed && ctrl.size() >= 3;
    i = j;
    if (curve.empty() || ctrl.size() < 2) continue;
    if (curve == "nose_bridge" && !opt.nose_bridge) continue;
    Stroke s;
    s.points = catmull_rom(ctrl, closed, opt.samples);
    s.widths = curve_widths(curve, s.points, closed);
    for (double& w : s.widths) w *= opt.width_scale;
    s.closed = closed;
    s.filled = closed && curve.rfind("brow", 0) == 0;
    s.kind = "feature";
    s.name = curve;
    if (opt.mouth_fill && closed && curve == "lip_inner") {
      Stroke mouth;
      mouth.points = s.points;
      mouth.widths.assign(s.points.size(), 0.01 * opt.width_scale);
      mouth.closed = mouth.filled = true;
      mouth.kind = "feature";
      mouth.name = "mouth";
      irises.push_back(std::move(mouth));
    }
    if (opt.irises && closed && curve.rfind("eye", 0) == 0) {
      Stroke iris;
      const std::string side = curve.size() > 4 ? curve.substr(4) : curve;
      if (iris_of(ctrl, s.points, "iris_" + side, opt.width_scale, iris)) irises.push_back(std::move(iris));
    }
    strokes.push_back(std::move(s));
  }
  // Irises and the mouth's fill first, so the lid and lip lines are drawn over their edges.
  irises.insert(irises.end(), strokes.begin(), strokes.end());
  return irises;
}

bool near_polygon(const Vec2& q, const std::vector<Vec2>& poly, double margin) {
  const size_t n = poly.size();
  if (n == 0) return false;
  double winding = 0, best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    const Vec2 a = poly[i] - q, b = poly[(i + 1) % n] - q, d = b - a;
    winding += std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
    const double t = d.squaredNorm() > 0 ? std::clamp(-a.dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * d).norm());
  }
  return (n >= 3 && std::abs(winding) > kPi) || best < margin;
}

Eigen::MatrixXi skin_triangles(const Mesh& mesh) {
  std::vector<Eigen::MatrixXi> parts;
  Eigen::Index rows = 0;
  for (size_t g = 0; g < mesh.groups.size(); ++g) {
    const std::string& m = mesh.groups[g].material;
    if (m != "M_Face" && m != "M_BackHead") continue;
    const int last = g + 1 < mesh.groups.size() ? mesh.groups[g + 1].first_face : mesh.num_faces();
    parts.push_back(mesh.triangles(mesh.groups[g].first_face, last));
    rows += parts.back().rows();
  }
  if (parts.empty()) return mesh.triangles();
  Eigen::MatrixXi F(rows, 3);
  Eigen::Index r = 0;
  for (const auto& p : parts) {
    F.middleRows(r, p.rows()) = p;
    r += p.rows();
  }
  return F;
}

Drawing draw_portrait(const Eigen::RowVectorXd& portrait, const Layout& layout, const Eigen::MatrixXd& V,
                      const Eigen::MatrixXi& F, const DrawOptions& opt) {
  if (!(opt.detail >= 0 && opt.detail <= 1)) throw InvalidInput("draw_portrait: detail level must be in [0, 1]");
  Drawing d;
  d.strokes = feature_strokes(portrait, layout, opt.features);
  if (F.rows() > 0 && (opt.silhouettes || opt.detail > 0)) {
    // Where things are, from the portrait: the openings (eyes, mouth) that the feature strokes
    // already draw, the nose's box, the lowest lip point and every control point.
    std::vector<std::vector<Vec2>> openings;
    std::vector<Vec2> points;
    Eigen::AlignedBox2d nose, lips;
    for (int i = 0; i < layout.size();) {
      const LayoutPoint& lp = layout.points[i];
      std::vector<Vec2> c;
      int j = i;
      for (; j < layout.size() && layout.points[j].curve == lp.curve; ++j) {
        c.emplace_back(portrait(2 * j), portrait(2 * j + 1));
        points.push_back(c.back());
        if (layout.points[j].region == "nose") nose.extend(c.back());
        if (layout.points[j].region.find("lip") != std::string::npos) lips.extend(c.back());
      }
      const bool opening = lp.region.find("eye") != std::string::npos || lp.curve == "lip_outer";
      if (lp.closed && opening && c.size() >= 3) openings.push_back(c);
      i = j;
    }
    const double bottom = lips.isEmpty() ? -std::numeric_limits<double>::infinity() : lips.min().y();
    // The cut below the chin follows the nose (rigid), not the lips, which drop with the jaw.
    const double cut = nose.isEmpty() ? bottom - opt.neck + 3.0 : nose.min().y() - opt.neck;
    if (opt.silhouettes) {
      SilhouetteOptions so;
      so.min_y = cut;
      so.exclude = openings;
      if (!lips.isEmpty()) {
        // The jaw and chin: where the face's underside turns away (n·z = 0.3 facing down).
        LevelLine jaw;
        jaw.level = 0.3;
        jaw.kind = "silhouette";
        jaw.name = "jaw";
        jaw.width = so.width;
        const double top = nose.isEmpty() ? bottom - 0.5 : nose.min().y() - 1.0;
        jaw.box = Eigen::AlignedBox2d(Vec2(-1e9, cut), Vec2(1e9, top));
        jaw.facing = Eigen::Vector3d(0, -1, 0);
        jaw.min_facing = 0.3;
        jaw.rising = LevelLine::Rising::Up;
        so.lines.push_back(jaw);
      }
      if (!nose.isEmpty()) {
        // The nose's sides: n·z = 0.55 on the nose, on the side wall (rising toward the ridge).
        LevelLine side;
        side.level = 0.55;
        side.kind = "nose";
        side.name = "nose_side";
        side.box = Eigen::AlignedBox2d(nose.min() - Vec2(0.8, 0.3), nose.max() + Vec2(0.8, 0.0));
        side.rising = LevelLine::Rising::TowardMidline;
        so.lines.push_back(side);
      }
      for (Stroke& s : silhouette_strokes(V, F, so)) d.strokes.push_back(std::move(s));
    }
    if (opt.detail > 0) {
      DetailOptions dopt;
      dopt.min_y = cut;
      dopt.features = points;
      dopt.exclude = openings;
      // Drop the parts of detail lines that double a mesh line already drawn (shading edges just
      // inside the outline): points within 0.4 cm of a silhouette or nose stroke.
      std::vector<Vec2> drawn;
      for (const Stroke& s : d.strokes)
        if (s.kind != "feature") drawn.insert(drawn.end(), s.points.begin(), s.points.end());
      std::vector<Stroke> kept;
      for (const Stroke& s : detail_strokes(V, F, opt.detail, dopt)) {
        Stroke piece = s;
        piece.points.clear();
        piece.widths.clear();
        auto flush = [&] {
          double L = 0;
          for (size_t k = 1; k < piece.points.size(); ++k) L += (piece.points[k] - piece.points[k - 1]).norm();
          if (L >= dopt.min_length) kept.push_back(piece);
          piece.points.clear();
          piece.widths.clear();
        };
        for (size_t k = 0; k < s.points.size(); ++k) {
          bool near = false;
          for (const Vec2& q : drawn)
            if ((q - s.points[k]).squaredNorm() < 0.16) {
              near = true;
              break;
            }
          if (near) {
            flush();
          } else {
            piece.points.push_back(s.points[k]);
            piece.widths.push_back(s.widths[k]);
          }
        }
        flush();
      }
      d.strokes.insert(d.strokes.begin(), kept.begin(), kept.end());
    }
  }
  d.bounds = stroke_bounds(d.strokes);
  return d;
}

Eigen::AlignedBox2d stroke_bounds(const std::vector<Stroke>& strokes) {
  Eigen::AlignedBox2d box;
  for (const Stroke& s : strokes)
    for (size_t i = 0; i < s.points.size(); ++i) {
      const double h = 0.5 * (i < s.widths.size() ? s.widths[i] : 0.0);
      box.extend(s.points[i] - Vec2(h, h));
      box.extend(s.points[i] + Vec2(h, h));
    }
  return box;
}

namespace {

// The area a variable-width stroke covers, as polygons to fill with the nonzero rule, all
// counter-clockwise so their union is filled: one trapezoid per segment (its width varying
// from one end to the other) and a round disc at every point for the joins and ends. Unlike a
// single offset outline this stays right where a stroke turns back on itself (contour cusps).
std::vector<std::vector<Vec2>> stroke_outline(const Stroke& s) {
  const size_t n = s.points.size();
  std::vector<std::vector<Vec2>> polys;
  auto width = [&](size_t i) { return i < s.widths.size() ? s.widths[i] : s.widths.empty() ? 0.0 : s.widths.back(); };
  auto ccw = [](std::vector<Vec2> p) {
    if (polygon_area(p) < 0) std::reverse(p.begin(), p.end());
    return p;
  };
  for (size_t i = 0; i < n; ++i) {
    const double r = 0.5 * width(i);
    if (!(r > 0) || !s.points[i].allFinite()) continue;
    const int sides = 10;
    std::vector<Vec2> disc;
    for (int k = 0; k < sides; ++k)
      disc.push_back(s.points[i] + r * Vec2(std::cos(2 * kPi * k / sides), std::sin(2 * kPi * k / sides)));
    polys.push_back(disc);
  }
  const size_t segments = s.closed && n > 2 ? n : (n == 0 ? 0 : n - 1);
  for (size_t i = 0; i < segments; ++i) {
    const size_t j = (i + 1) % n;
    const Vec2 d = s.points[j] - s.points[i];
    const double L = d.norm();
    if (!(L > 0) || !std::isfinite(L) || !std::isfinite(width(i) + width(j))) continue;
    const Vec2 nrm(-d.y() / L, d.x() / L);
    polys.push_back(ccw({s.points[i] + 0.5 * width(i) * nrm, s.points[j] + 0.5 * width(j) * nrm,
                         s.points[j] - 0.5 * width(j) * nrm, s.points[i] - 0.5 * width(i) * nrm}));
  }
  return polys;
}

std::string colour_of(const Stroke& s) {
  if (s.name.rfind("iris", 0) == 0) return "#3a3a3a";
  if (s.name == "mouth") return "#bdbdbd";
  if (s.kind == "silhouette") return "#1a1a1a";
  if (s.kind == "nose") return "#2a2a2a";
  if (s.kind == "detail") return "#555555";
  return "#000000";
}

}  // namespace

std::string svg_of(const Drawing& drawing, const SvgOptions& opt) {
  Eigen::AlignedBox2d box = drawing.bounds;
  if (box.isEmpty()) box = stroke_bounds(drawing.strokes);
  if (box.isEmpty()) box = Eigen::AlignedBox2d(Vec2(-1, -1), Vec2(1, 1));
  const double side = std::max({box.sizes().x(), box.sizes().y(), 1e-6});
  const double m = opt.margin * side;
  const Vec2 lo = box.min() - Vec2(m, m), hi = box.max() + Vec2(m, m);
  const double scale = opt.size / std::max(hi.x() - lo.x(), hi.y() - lo.y());
  const int W = static_cast<int>(std::lround((hi.x() - lo.x()) * scale));
  const int H = static_cast<int>(std::lround((hi.y() - lo.y()) * scale));
  auto px = [&](const Vec2& p) { return Vec2((p.x() - lo.x()) * scale, (hi.y() - p.y()) * scale); };
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(2);
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 "
    << W << " " << H << "\">\n";
  if (opt.background) o << "<rect x=\"0\" y=\"0\" width=\"" << W << "\" height=\"" << H << "\" fill=\"white\"/>\n";
  auto path_of = [&](const std::vector<Vec2>& ring) {
    std::ostringstream d;
    d.setf(std::ios::fixed);
    d.precision(2);
    for (size_t i = 0; i < ring.size(); ++i) {
      const Vec2 q = px(ring[i]);
      d << (i == 0 ? "M" : "L") << q.x() << " " << q.y() << " ";
    }
    d << "Z ";
    return d.str();
  };
  const char* kinds[] = {"detail", "silhouette", "nose", "feature"};
  for (const char* kind : kinds) {
    bool any = false;
    for (const Stroke& s : drawing.strokes) any = any || s.kind == kind;
    if (!any) continue;
    o << "<g class=\"" << kind << "\">\n";
    for (const Stroke& s : drawing.strokes) {
      if (s.kind != kind || s.points.empty()) continue;
      const std::string colour = colour_of(s);
      if (s.filled && s.points.size() >= 3)
        o << "<path d=\"" << path_of(s.points) << "\" fill=\"" << colour << "\"/>\n";
      std::string d;
      for (const auto& ring : stroke_outline(s)) d += path_of(ring);
      o << "<path d=\"" << d << "\" fill=\"" << colour << "\" fill-rule=\"nonzero\"/>\n";
    }
    o << "</g>\n";
  }
  if (opt.control_points.size() >= 2) {
    o << "<g class=\"control-points\">\n";
    for (Eigen::Index i = 0; i + 1 < opt.control_points.size(); i += 2) {
      const Vec2 q = px(Vec2(opt.control_points(i), opt.control_points(i + 1)));
      o << "<circle cx=\"" << q.x() << "\" cy=\"" << q.y() << "\" r=\"2.5\" fill=\"#d02020\"/>\n";
    }
    o << "</g>\n";
  }
  o << "</svg>\n";
  return o.str();
}

void write_svg(const std::string& path, const Drawing& drawing, const SvgOptions& opt) {
  write_file_atomic(path, svg_of(drawing, opt));
}

}  // namespace mien
