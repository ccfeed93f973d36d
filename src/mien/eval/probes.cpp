#include "mien/eval/probes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/QR>

#include "mien/core/errors.h"
#include "mien/mocap/frames.h"
#include "mien/poser/handles.h"

namespace mien {

namespace {

int index_of(const std::vector<std::string>& names, const std::string& n) {
  const auto it = std::find(names.begin(), names.end(), n);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

// Every expression a probe names must be the kit's: run_probe indexes the weights by them.
void check_names(const Probe& p, const std::vector<std::string>& names) {
  for (const auto* v : {&p.intended, &p.other, &p.released, &p.other_released, &p.unwanted})
    for (const auto& n : *v)
      if (index_of(names, n) < 0) throw InvalidInput("probe " + p.name + ": the face kit has no expression '" + n + "'");
}

int point(const Layout& L, const std::string& name) {
  if (const auto i = L.index_of(name)) return *i;
  throw InvalidInput("probes: the portrait layout has no point '" + name + "'");
}

std::vector<int> points_with(const Layout& L, const std::string& curve, const std::string& part) {
  std::vector<int> out;
  for (int i = 0; i < L.size(); ++i)
    if (L.points[i].curve == curve && L.points[i].name.find(part) != std::string::npos) out.push_back(i);
  return out;
}

void count(std::vector<std::pair<std::string, int>>& v, const std::string& key) {
  for (auto& [k, n] : v)
    if (k == key) return void(++n);
  v.emplace_back(key, 1);
}

// The largest rise of the `shapes` plus what the change of their antagonists draws on `points`, fitted
// by those shapes (unbounded least squares on the points' coordinates): a drag from a raised brow that
// releases the raise lowers it as much as browDown would, and counts as that much browDown. The share
// (linear_share) holds the antagonists at the start's weights, so the score must count their change
// in its units, or a release, which a user lowering a raised brow means, would count as nothing.
double intended_motion(const std::vector<std::string>& shapes, const std::vector<std::string>& antagonists,
                       const std::vector<int>& points, const Eigen::MatrixXd& Bp, const std::vector<std::string>& names,
                       const Eigen::VectorXd& dw) {
  Eigen::VectorXd own(shapes.size());
  for (size_t j = 0; j < shapes.size(); ++j) own(j) = dw(index_of(names, shapes[j]));
  if (shapes.empty()) return -1;
  Eigen::VectorXd fit = Eigen::VectorXd::Zero(shapes.size());
  if (!antagonists.empty()) {
    Eigen::MatrixXd A(2 * points.size(), shapes.size());
    Eigen::VectorXd b = Eigen::VectorXd::Zero(A.rows());
    for (size_t k = 0; k < points.size(); ++k)
      for (int c = 0; c < 2; ++c) {
        const int row = 2 * points[k] + c;
        for (size_t j = 0; j < shapes.size(); ++j) A(2 * k + c, j) = Bp(row, index_of(names, shapes[j]));
        for (const auto& a : antagonists) b(2 * k + c) += Bp(row, index_of(names, a)) * dw(index_of(names, a));
      }
    fit = A.colPivHouseholderQr().solve(b);
  }
  return (own + fit).maxCoeff();
}

}  // namespace

bool probe_weak(const ProbeTrial& t) { return !(t.moved >= 0.9 * t.share); }
bool probe_other_strong(const ProbeTrial& t) { return t.other > 0.5 * std::max(0.0, t.moved); }
bool probe_leaks(const ProbeTrial& t) { return t.unrelated > 0.15; }

std::string expression_group(const std::string& n) {
  for (const char* g : {"brow", "eye", "cheek", "nose", "jaw", "mouth"})
    if (n.rfind(g, 0) == 0) return g;
  return "other";
}

std::vector<Probe> default_probes(const Layout& L, const FaceKit& kit) {
  const std::vector<std::string>& names = kit.expression_names();
  // Which kit suffix is the subject's left (+x): the side whose smile moves the +x corner more.
  const int cl = point(L, "lip_outer_corner_left"), cr = point(L, "lip_outer_corner_right");
  if (index_of(names, "mouthSmile_L") < 0) throw InvalidInput("probes: the face kit has no mouthSmile_L");
  const Eigen::MatrixXd B = kit.expression_basis({L.points[cl].vertex, L.points[cr].vertex});
  const int s = index_of(names, "mouthSmile_L");
  const bool l_is_left = B.block<3, 1>(0, s).norm() >= B.block<3, 1>(3, s).norm();
  auto sfx = [&](int side) { return (side > 0) == l_is_left ? std::string("_L") : std::string("_R"); };
  std::vector<Probe> out;
  auto sided = [&](const std::string& name, int side, std::vector<int> pts, Eigen::Vector2d off,
                   std::vector<std::string> shapes, std::vector<std::string> unrelated,
                   std::vector<std::string> antagonists) {
    Probe p;
    p.name = name + (side > 0 ? "_L" : "_R");  // probe names use the subject's side
    p.points = std::move(pts);
    p.offset = off;
    p.side = side;
    for (const auto& sh : shapes) {
      p.intended.push_back(sh + sfx(side));
      p.other.push_back(sh + sfx(-side));
    }
    for (const auto& sh : antagonists) {
      p.released.push_back(sh + sfx(side));
      p.other_released.push_back(sh + sfx(-side));
    }
    p.unrelated_groups = std::move(unrelated);
    out.push_back(p);
  };
  for (int side : {+1, -1}) {
    const std::string lr = side > 0 ? "left" : "right";
    const std::vector<int> brow = L.in_region(lr + "_brow");
    // Each brow and corner probe's antagonists (Probe::released): the shapes that move the part the
    // other way, the brow lowerer against the raisers, the corner's raiser (zygomaticus) against its
    // depressor (RefineOptions::antagonists).
    sided("brow_up", side, brow, {0, 0.3}, {"browInnerUp", "browOuterUp"}, {"eye", "mouth", "jaw"}, {"browDown"});
    // Lowered brows draw together (the corrugator): 3 mm down and 3 mm toward the midline, as
    // the kit's browDown and the data's lowered brows move (docs/ACCURACY.md, "brow down").
    sided("brow_down", side, brow, {-side * 0.3, -0.3}, {"browDown"}, {"eye", "mouth", "jaw"},
          {"browInnerUp", "browOuterUp"});
    const std::vector<int> corner = {point(L, "lip_outer_corner_" + lr), point(L, "lip_inner_corner_" + lr)};
    sided("corner_up", side, corner, {0, 0.4}, {"mouthSmile"}, {"brow", "eye", "jaw"}, {"mouthFrown"});
    sided("corner_out", side, corner, {side * 0.4, 0}, {"mouthStretch", "mouthDimple"}, {"brow", "eye", "jaw"}, {});
    sided("corner_down", side, corner, {0, -0.4}, {"mouthFrown"}, {"brow", "eye", "jaw"}, {"mouthSmile"});
    Probe lid;
    lid.name = std::string("lid_down") + (side > 0 ? "_L" : "_R");
    lid.points = points_with(L, "eye_" + lr, "upper");
    lid.close_lid = true;
    lid.side = side;
    lid.intended = {"eyeBlink" + sfx(side)};
    lid.other = {"eyeBlink" + sfx(-side)};
    // The lid's raiser (eyeWide: the levator) is the blink's antagonist: a lid dragged down from a wide
    // eye is met by letting the raise go as well as by the blink, and that counts as blink, in its
    // units on the dragged points (as brow_down counts a raise let go).
    lid.released = {"eyeWide" + sfx(side)};
    lid.other_released = {"eyeWide" + sfx(-side)};
    lid.unrelated_groups = {"brow", "mouth", "jaw"};
    out.push_back(lid);
  }
  // The studio's user drags one point at a time (issue 9): one brow point (the upper edge's inner
  // middle one) raises the brow as a whole; one outer mouth corner up and out is a smirk on its side
  // (its inner corner moves with it: a corner is one handle, poser/handles.h).
  // The brow point goes 3 mm up along the two raisers' joint motion there (as brow_down drags along
  // browDown): a point dragged straight up is met by the two raisers only with one of them below 0, since
  // both move it outward too, so the linear share of a straight drag (0.56) asks more than a raise needs.
  for (int side : {+1, -1}) {
    const std::string lr = side > 0 ? "left" : "right";
    const int b = point(L, "brow_" + lr + "_upper_1");
    const Eigen::MatrixXd R = kit.expression_basis({L.points[b].vertex});
    Eigen::Vector2d raise = Eigen::Vector2d::Zero();
    for (const char* sh : {"browInnerUp", "browOuterUp"}) {
      const int e = index_of(names, sh + sfx(side));
      if (e < 0) throw InvalidInput(std::string("probes: the face kit has no ") + sh + sfx(side));
      raise += R.block<2, 1>(0, e);
    }
    if (raise.y() <= 1e-9) throw InvalidInput("probes: the face kit's brow raisers do not raise the brow");
    sided("brow_point_up", side, {b}, 0.3 * raise / raise.y(), {"browInnerUp", "browOuterUp"}, {"eye", "mouth", "jaw"},
          {"browDown"});
    sided("smirk", side, {point(L, "lip_outer_corner_" + lr)}, {side * 0.4, 0.4}, {"mouthSmile"}, {"brow", "eye", "jaw"},
          {"mouthFrown"});
  }
  // Symmetric on: a point and its mirror dragged together, the rest predicted. Both outer corners 4 mm
  // up and 4 mm out is a smile, not a pucker working against a stretch (the two cancel on the corners
  // and lift the upper lip; docs/ACCURACY.md, probes' thirteenth and fourteenth rounds)…
  {
    Probe smile;
    smile.name = "smile_sym";
    // +x is the subject's left; the points ascending, as every probe's.
    smile.points = {std::min(cl, cr), std::max(cl, cr)};
    for (int i : smile.points) smile.offsets.emplace_back(i == cl ? 0.4 : -0.4, 0.4);
    smile.intended = {"mouthSmile_L", "mouthSmile_R"};
    smile.released = {"mouthFrown_L", "mouthFrown_R"};
    smile.unwanted = {"mouthPucker"};
    smile.unrelated_groups = {"brow", "eye", "jaw"};
    out.push_back(smile);
  }
  // …and both upper lids' middle points 85% of the way onto the lower lid is a near blink, not a look
  // down (the frames whose lids are there look down as much as they blink).
  {
    Probe lids;
    lids.name = "lids_85_sym";
    lids.points = {point(L, "eye_left_upper_2"), point(L, "eye_right_upper_2")};
    std::sort(lids.points.begin(), lids.points.end());
    lids.close_lid = true;
    lids.close_fraction = 0.85;
    lids.intended = {"eyeBlink_L", "eyeBlink_R"};
    lids.unwanted = {"eyeLookDown_L", "eyeLookDown_R"};
    lids.released = {"eyeWide_L", "eyeWide_R"};  // the lids' raisers let go count as blink, as for lid_down
    lids.unrelated_groups = {"brow", "mouth", "jaw"};
    out.push_back(lids);
  }
  Probe jaw;
  jaw.name = "jaw_open";
  jaw.points = L.in_region("lower_lip");
  jaw.offset = {0, -1.2};
  jaw.intended = {"jawOpen"};
  jaw.unrelated_groups = {"brow", "eye"};
  out.push_back(jaw);
  // A user's report: the lower lip's middle point alone dragged 40 px down in the studio (its default
  // view at 1280×800 px draws 20.88 px/cm: 19.2 mm) opened the jaw and smiled 0.42 on both sides. The
  // drag means the jaw or the lower lip down, not a smile.
  Probe lip_point;
  lip_point.name = "lip_point_down";
  lip_point.points = {point(L, "lip_outer_lower_3")};
  lip_point.offset = {0, -1.92};
  lip_point.intended = {"jawOpen", "mouthLowerDown_L", "mouthLowerDown_R"};
  // The corners held up by a dimple or a pucker instead of the smile are no jaw drop either (the smile
  // probes count the pucker so): without them the smile's unseen pairs passed this probe by moving
  // the corners' hold to shapes it did not count (review17; docs/ACCURACY.md, probes' nineteenth round).
  lip_point.unwanted = {"mouthSmile_L", "mouthSmile_R", "mouthPucker", "mouthDimple_L", "mouthDimple_R"};
  lip_point.unrelated_groups = {"brow", "eye"};
  out.push_back(lip_point);
  Probe press;
  press.name = "lips_pressed";
  // The outer lip lines close in on the contact line along the kit's own rolls, 2 mm at each lip's
  // centre: mouthRollUpper lowers the upper line 5.5 mm at the centre and 2.6 mm at the ends per
  // unit, mouthRollLower lifts the lower line likewise, and mouthPress moves it < 1 mm. A uniform
  // 2 mm (the eighth round's probe) is a shape none of them draws: the lines meet at the corners,
  // so the lips thin most at the centre (as brow_down drags along the kit's browDown; ACCURACY.md,
  // probes' ninth round).
  {
    const int ru = index_of(names, "mouthRollUpper"), rl = index_of(names, "mouthRollLower");
    if (ru < 0 || rl < 0) throw InvalidInput("probes: the face kit has no mouthRollUpper or mouthRollLower");
    const std::vector<int> up = points_with(L, "lip_outer", "upper"), lo = points_with(L, "lip_outer", "lower");
    std::vector<int> both = up;
    both.insert(both.end(), lo.begin(), lo.end());
    std::vector<int> vs;
    for (int i : both) vs.push_back(L.points[i].vertex);
    const Eigen::MatrixXd R = kit.expression_basis(vs);  // 3 rows per point
    // Scaled so the lip's largest vertical motion is 2 mm.
    auto scale = [&](size_t from, size_t to, int col) {
      double m = 0;
      for (size_t k = from; k < to; ++k) m = std::max(m, std::abs(R(3 * k + 1, col)));
      if (m <= 1e-9) throw InvalidInput("probes: the face kit's lip roll does not move the outer lip line");
      return 0.2 / m;
    };
    const double su = scale(0, up.size(), ru), sl = scale(up.size(), both.size(), rl);
    for (size_t k = 0; k < both.size(); ++k) {
      const bool upper = k < up.size();
      press.points.push_back(both[k]);
      press.offsets.push_back((upper ? su : sl) * R.block<2, 1>(3 * k, upper ? ru : rl));
    }
  }
  // Pressing thins the lips: the press and roll shapes all do it. Their antagonists push the lips out
  // where the rolls turn them in: the funnel (the upper line 6 mm up, the lower 9 mm down per unit) and
  // the pucker, which the portrait tells from the funnel poorly (a kit-posed funnel 0.3 solves partly
  // as a pucker). From a funnelled start (an "o", the jaw open) the press is met by letting them go,
  // and that counts as press (Probe::released; docs/ACCURACY.md, probes' thirteenth round).
  press.intended = {"mouthPress_L", "mouthPress_R", "mouthRollUpper", "mouthRollLower"};
  press.released = {"mouthFunnel", "mouthPucker"};
  press.unrelated_groups = {"brow", "eye"};
  out.push_back(press);
  Probe pucker;
  pucker.name = "pucker";
  pucker.points = {cl, cr, point(L, "lip_inner_corner_left"), point(L, "lip_inner_corner_right")};
  std::sort(pucker.points.begin(), pucker.points.end());
  pucker.inward = pucker.points;
  pucker.offset = {0.6, 0};
  pucker.intended = {"mouthPucker"};
  pucker.unrelated_groups = {"brow", "eye", "jaw"};
  out.push_back(pucker);
  for (const auto& p : out) check_names(p, names);
  return out;
}

Eigen::RowVectorXd probe_target(const Probe& p, const Layout& L, const Eigen::RowVectorXd& start) {
  Eigen::RowVectorXd t = start;
  if (p.close_lid) {
    // Each upper-lid point onto the lower-lid point beneath it (eye lower_k lies under upper_k).
    for (int u : p.points) {
      std::string n = L.points[u].name;
      n.replace(n.find("upper"), 5, "lower");
      const double lower = start(2 * point(L, n) + 1);
      // Fully closed: the lower lid's y itself (u + 1·(l − u) can miss it by a rounding step).
      t(2 * u + 1) = p.close_fraction == 1 ? lower : start(2 * u + 1) + p.close_fraction * (lower - start(2 * u + 1));
    }
    return t;
  }
  if (!p.offsets.empty()) {
    if (p.offsets.size() != p.points.size()) throw InvalidInput("probe " + p.name + ": one offset per point");
    for (size_t k = 0; k < p.points.size(); ++k) t.segment<2>(2 * p.points[k]) += p.offsets[k].transpose();
    return t;
  }
  const bool pucker = !p.inward.empty() && p.offset.y() == 0;
  for (int i : p.points) {
    const bool in = std::find(p.inward.begin(), p.inward.end(), i) != p.inward.end();
    Eigen::Vector2d d = p.offset;
    if (pucker && in) d = {start(2 * i) > 0 ? -std::abs(p.offset.x()) : std::abs(p.offset.x()), 0};
    else if (in) d = -p.offset;  // lips pressed: the lower half moves the other way
    t.segment<2>(2 * i) += d.transpose();
  }
  return t;
}

double linear_share(const Probe& p, const Eigen::MatrixXd& Bp, const Eigen::RowVectorXd& p0,
                    const std::vector<std::string>& names, const Eigen::VectorXd& w_start,
                    const Eigen::RowVectorXd& target) {
  std::vector<int> S;
  for (const auto& n : p.intended) S.push_back(index_of(names, n));
  std::vector<int> rows;
  for (int i : p.points) rows.insert(rows.end(), {2 * i, 2 * i + 1});
  const Eigen::RowVectorXd base = p0 + (Bp * w_start).transpose();
  Eigen::MatrixXd A(rows.size(), S.size());
  Eigen::VectorXd b(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t j = 0; j < S.size(); ++j) A(r, j) = Bp(rows[r], S[j]);
    b(r) = target(rows[r]) - base(rows[r]);
  }
  // Bounded least squares by projected Gauss–Seidel (a handful of unknowns).
  const Eigen::MatrixXd H = A.transpose() * A + 1e-9 * Eigen::MatrixXd::Identity(S.size(), S.size());
  const Eigen::VectorXd g = A.transpose() * b;
  Eigen::VectorXd d = Eigen::VectorXd::Zero(S.size());
  for (int sweep = 0; sweep < 500; ++sweep)
    for (size_t j = 0; j < S.size(); ++j) {
      const double r = H.row(j).dot(d) - g(j);
      d(j) = std::clamp(d(j) - r / H(j, j), -w_start(S[j]), 1.0 - w_start(S[j]));
    }
  return S.empty() ? 0.0 : d.maxCoeff();
}

std::vector<int> propagated_points(const Eigen::RowVectorXd& before, const Eigen::RowVectorXd& after,
                                   const std::vector<int>& placed) {
  if (before.size() != after.size()) throw InvalidInput("propagated points: portraits of different sizes");
  std::vector<int> out;
  for (int i = 0; 2 * i < before.size(); ++i)
    if ((after.segment<2>(2 * i) - before.segment<2>(2 * i)).norm() > 1e-9 &&
        std::find(placed.begin(), placed.end(), i) == placed.end())
      out.push_back(i);
  return out;
}

std::vector<int> predicted_after_drag(const Eigen::RowVectorXd& before, const Eigen::RowVectorXd& after,
                                      const std::vector<int>& placed, const std::vector<int>& earlier) {
  std::vector<int> out = propagated_points(before, after, placed);
  for (int i : earlier) {
    if (i < 0 || 2 * i + 1 >= before.size()) throw InvalidInput("predicted points: point " + std::to_string(i) + " out of range");
    if (std::find(placed.begin(), placed.end(), i) == placed.end() &&
        after.segment<2>(2 * i) == before.segment<2>(2 * i))
      out.push_back(i);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

ProbeTrial run_probe(const Probe& p, const Database& db, const Eigen::MatrixXd& Bp, const Eigen::RowVectorXd& p0,
                     const Eigen::RowVectorXd& start, const Eigen::VectorXd& w_start, bool propagation,
                     const ProbeEdit& edit, const ProbeSolve& solve) {
  const std::vector<std::string>& names = db.weight_names;
  check_names(p, names);  // a hand-built probe may name what the kit lacks
  const Eigen::RowVectorXd target = probe_target(p, db.portrait_layout, start);
  ProbeTrial t;
  t.share = linear_share(p, Bp, p0, names, w_start, target);
  // The reference: the start solved in the same (edit) mode, so only the drag's effect counts.
  // With propagation off the rest of the dragged points' regions stays behind, stale (RefineOptions::stale_weight).
  // The user's drag is of handles (a mouth corner's two points move as one): the share and the scores
  // are the probe's points', what is dragged and placed is the handles'.
  const HandleDrag h = with_handles(db.portrait_layout, start, target, p.points);
  const std::vector<int> stale = propagation ? std::vector<int>{} : stale_points(db.portrait_layout, h.moved);
  const Eigen::VectorXd w_ref = solve(start, h.moved, stale, {});
  const Eigen::RowVectorXd edited = edit(start, h.to, h.moved, propagation);
  const Eigen::VectorXd w = solve(edited, h.moved, stale, propagated_points(start, edited, h.moved));
  const Eigen::VectorXd dw = w - w_ref;
  t.moved_own = -1;
  for (const auto& n : p.intended) t.moved_own = std::max(t.moved_own, dw(index_of(names, n)));
  t.moved = intended_motion(p.intended, p.released, p.points, Bp, names, dw);
  if (!p.other.empty()) {
    std::vector<int> mirror;
    for (int i : p.points) {
      const int m = db.portrait_layout.points[i].mirror;
      if (m < 0) throw InvalidInput("probe " + p.name + ": point " + db.portrait_layout.points[i].name + " has no mirror");
      mirror.push_back(m);
    }
    t.other = std::max(0.0, intended_motion(p.other, p.other_released, mirror, Bp, names, dw));
  }
  for (int e = 0; e < static_cast<int>(names.size()); ++e) {
    const std::string g = expression_group(names[e]);
    if (std::find(p.unrelated_groups.begin(), p.unrelated_groups.end(), g) == p.unrelated_groups.end()) continue;
    if (std::abs(dw(e)) > t.unrelated) t.unrelated = std::abs(dw(e)), t.unrelated_name = names[e];
  }
  for (const auto& n : p.unwanted)
    if (const int e = index_of(names, n); std::abs(dw(e)) > t.unrelated) t.unrelated = std::abs(dw(e)), t.unrelated_name = n;
  t.ok = !probe_weak(t) && !probe_other_strong(t) && !probe_leaks(t);
  return t;
}

std::vector<ProbeRow> run_probes(const std::vector<Probe>& probes, const Database& db, const FaceKit& kit,
                                 const MotionFrames& held_out, const ProbeOptions& opt, const ProbeEdit& edit,
                                 const ProbeSolve& solve) {
  if (db.weight_names != kit.expression_names())
    throw InvalidInput("probes: the database was built with a different face kit");
  const Layout& L = db.portrait_layout;
  const Eigen::MatrixXd B3 = kit.expression_basis(L.vertices());
  Eigen::MatrixXd Bp(2 * L.size(), B3.cols());
  for (int i = 0; i < L.size(); ++i) Bp.middleRows(2 * i, 2) = B3.middleRows(3 * i, 2);
  const Eigen::RowVectorXd p0 = db.neutral_portrait;
  const Eigen::Index E = Bp.cols();
  std::vector<int> rows;
  const int n = std::min(opt.frames, held_out.size());
  for (int j = 0; j < n; ++j) rows.push_back(static_cast<int>((static_cast<long>(j) * held_out.size() + held_out.size() / 2) / n));
  std::vector<ProbeRow> out;
  for (const Probe& p : probes)
    for (bool prop : {false, true}) {
      ProbeRow r;
      r.probe = p.name;
      r.propagation = prop;
      r.neutral = run_probe(p, db, Bp, p0, p0, Eigen::VectorXd::Zero(E), prop, edit, solve);
      for (int f : rows) {
        const Eigen::VectorXd w0 = held_out.weights.row(f).transpose();
        const ProbeTrial t = run_probe(p, db, Bp, p0, held_out.portraits.row(f), w0, prop, edit, solve);
        if (t.share < 0.1) continue;  // already as far as the kit goes: nothing to ask for
        ++r.frames;
        r.frames_ok += t.ok;
        if (!t.ok) r.failed.emplace_back(f, t);
        r.failed_weak += probe_weak(t);
        r.failed_other += probe_other_strong(t);
        if (probe_leaks(t)) {
          ++r.failed_leak;
          count(r.leak_groups, expression_group(t.unrelated_name));
          count(r.leak_shapes, t.unrelated_name);
        }
        r.share_mean += t.share;
        r.moved_mean += t.moved;
        r.other_mean += t.other;
        r.unrelated_mean += t.unrelated;
      }
      if (r.frames)
        for (double* v : {&r.share_mean, &r.moved_mean, &r.other_mean, &r.unrelated_mean}) *v /= r.frames;
      out.push_back(r);
    }
  return out;
}

std::string probes_markdown(const std::vector<ProbeRow>& rows) {
  std::ostringstream o;
  char b[512];
  o << "| probe | propagation | share | moved side | other side | unrelated (largest) | ok | held-out frames | ok | "
       "share | moved | other | unrelated |\n|---|---|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|\n";
  int ok_n = 0, ok_f = 0, frames = 0;
  for (const auto& r : rows) {
    const ProbeTrial& t = r.neutral;
    std::snprintf(b, sizeof b, "| %s | %s | %.2f | %.2f | %.2f | %.2f %s | %s | %d | %d%% | %.2f | %.2f | %.2f | %.2f |\n",
                  r.probe.c_str(), r.propagation ? "on" : "off", t.share, t.moved, t.other, t.unrelated,
                  t.unrelated_name.c_str(), t.ok ? "yes" : "**no**", r.frames,
                  r.frames ? 100 * r.frames_ok / r.frames : 0, r.share_mean, r.moved_mean, r.other_mean,
                  r.unrelated_mean);
    o << b;
    ok_n += t.ok;
    ok_f += r.frames_ok;
    frames += r.frames;
  }
  std::snprintf(b, sizeof b, "\nfrom neutral: %d of %zu probes do what was meant; from held-out frames: %d of %d trials\n",
                ok_n, rows.size(), ok_f, frames);
  o << b;
  if (frames > 0) o << "\nfailing held-out trials by kind:\n\n" << probe_failures_markdown(rows);
  return o.str();
}

std::string probe_failures_markdown(const std::vector<ProbeRow>& rows) {
  std::ostringstream o;
  o << "| probe | propagation | held-out trials | failing | moved side weak | other side strong | leak | leak into (trials) |\n"
       "|---|---|---:|---:|---:|---:|---:|---|\n";
  int n = 0, f = 0, w = 0, s = 0, l = 0;
  std::vector<std::pair<std::string, int>> groups;
  auto list = [](std::vector<std::pair<std::string, int>> v) {
    std::stable_sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    std::string out;
    for (const auto& [k, c] : v) out += (out.empty() ? "" : ", ") + k + " " + std::to_string(c);
    return out;
  };
  for (const auto& r : rows) {
    const int failing = r.frames - r.frames_ok;
    n += r.frames, f += failing, w += r.failed_weak, s += r.failed_other, l += r.failed_leak;
    for (const auto& [g, c] : r.leak_groups)
      for (int k = 0; k < c; ++k) count(groups, g);
    if (failing == 0) continue;
    o << "| " << r.probe << " | " << (r.propagation ? "on" : "off") << " | " << r.frames << " | " << failing << " | "
      << r.failed_weak << " | " << r.failed_other << " | " << r.failed_leak << " | " << list(r.leak_shapes) << " |\n";
  }
  o << "| **all** | | " << n << " | " << f << " | " << w << " | " << s << " | " << l << " | " << list(groups) << " |\n";
  return o.str();
}

std::string probe_failed_trials_markdown(const std::vector<ProbeRow>& rows) {
  std::ostringstream o;
  o << "| probe | propagation | frame | share | moved | other | unrelated | shape | fails |\n"
       "|---|---|---:|---:|---:|---:|---:|---|---|\n";
  char b[512];
  for (const auto& r : rows)
    for (const auto& [f, t] : r.failed) {
      std::string why;
      if (probe_weak(t)) why += "weak";
      if (probe_other_strong(t)) why += std::string(why.empty() ? "" : ", ") + "other";
      if (probe_leaks(t)) why += std::string(why.empty() ? "" : ", ") + "leak";
      std::snprintf(b, sizeof b, "| %s | %s | %d | %.2f | %.2f | %.2f | %.2f | %s | %s |\n", r.probe.c_str(),
                    r.propagation ? "on" : "off", f, t.share, t.moved, t.other, t.unrelated, t.unrelated_name.c_str(),
                    why.c_str());
      o << b;
    }
  return o.str();
}

}  // namespace mien
