#include "mien/eval/study.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/eval/probes.h"
#include "mien/poser/handles.h"

namespace mien {

namespace {
double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
bool ends_with(const std::string& s, const std::string& t) {
  return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
}

// One drag of the simulated user: point q of `cur` onto its target. With Symmetric allowed the
// drag also moves q's mirror point by the mirrored offset, which the user turns on when that puts
// the mirror point within symmetric_cm of its own target. Every placed point not moved is pinned.
struct Drag {
  std::vector<int> moving;  ///< ascending
  Eigen::RowVectorXd to;    ///< cur with the moving points where the drag puts them
  std::vector<int> pins;
};
Drag drag_onto_target(const Layout& portrait, const Eigen::RowVectorXd& cur, const Eigen::RowVectorXd& target,
                      const std::vector<int>& placed, int q, bool symmetric, double symmetric_cm) {
  Drag g;
  g.moving = {q};
  g.to = cur;
  g.to.segment<2>(2 * q) = target.segment<2>(2 * q);
  const int mirror = portrait.points[q].mirror;
  if (symmetric && mirror >= 0 && mirror != q) {
    const Eigen::Vector2d dp = (target.segment<2>(2 * q) - cur.segment<2>(2 * q)).transpose();
    const Eigen::Vector2d at = cur.segment<2>(2 * mirror).transpose() + Eigen::Vector2d(-dp.x(), dp.y());
    if ((at - target.segment<2>(2 * mirror).transpose()).norm() <= symmetric_cm) {
      g.moving.push_back(mirror);
      g.to.segment<2>(2 * mirror) = at.transpose();
    }
  }
  HandleDrag h = with_handles(portrait, cur, g.to, g.moving, placed);  // a mouth corner's two points move as one
  g.moving = std::move(h.moved);
  g.to = std::move(h.to);
  for (int p : placed)
    if (!std::binary_search(g.moving.begin(), g.moving.end(), p)) g.pins.push_back(p);
  return g;
}

// The drags a user may make of point q: drag_onto_target's, and with try_symmetric_cm > 0 also the
// same drag with Symmetric on whenever that puts the mirror point within try_symmetric_cm of its
// target and closer than it is (a user who sees both sides need about the same move), the mirror
// placed where the mirrored offset puts it, on its target or not, as the studio places it.
std::vector<Drag> drags_of_point(const Layout& portrait, const Eigen::RowVectorXd& cur, const Eigen::RowVectorXd& target,
                                 const std::vector<int>& placed, int q, bool symmetric, double symmetric_cm,
                                 double try_symmetric_cm) {
  std::vector<Drag> out{drag_onto_target(portrait, cur, target, placed, q, symmetric, symmetric_cm)};
  const int mirror = portrait.points[q].mirror;
  if (!symmetric || try_symmetric_cm <= 0 || mirror < 0 || mirror == q ||
      std::binary_search(out[0].moving.begin(), out[0].moving.end(), mirror))  // Symmetric already on
    return out;
  const Eigen::Vector2d dp = (target.segment<2>(2 * q) - cur.segment<2>(2 * q)).transpose();
  const Eigen::Vector2d now = cur.segment<2>(2 * mirror).transpose();
  const Eigen::Vector2d at = now + Eigen::Vector2d(-dp.x(), dp.y());
  const Eigen::Vector2d goal = target.segment<2>(2 * mirror).transpose();
  if ((at - goal).norm() >= (now - goal).norm() || (at - goal).norm() > try_symmetric_cm) return out;
  Drag g = drag_onto_target(portrait, cur, target, placed, q, true, 1e300);
  out.push_back(std::move(g));
  return out;
}

// Where the simulated user is: the edited portrait, the points placed (pinned in propagation and
// in the solve) and predicted (moved by propagation, not placed), and the solved weights.
struct Posed {
  Eigen::RowVectorXd cur;
  std::vector<int> placed, predicted;
  std::vector<int> held;  ///< StudyOptions::pin_holds_only: pinned (in placed) for propagation only
  Eigen::VectorXd w;
  FaceHold hold;  ///< the hold the last drag's solve took (StudyOptions::hold_pinned)
  double seen = 0;  ///< the trying user: how far its ghost looks from the target portrait
};
}  // namespace

double face_area_error_mm(const Eigen::MatrixXd& B, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                          const std::vector<int>* verts, FaceErrorPart part) {
  if (B.rows() % 3 != 0 || B.cols() != a.size() || b.size() != a.size())
    throw InvalidInput("study: face error: the weights do not match the basis");
  const Eigen::VectorXd d = B * (a - b);
  const int V = static_cast<int>(B.rows() / 3);
  auto one = [&](int v) {
    if (v < 0 || v >= V) throw InvalidInput("study: face error: vertex " + std::to_string(v) + " out of range");
    return part == FaceErrorPart::Plane   ? d.segment<2>(3 * v).norm()
           : part == FaceErrorPart::Depth ? std::abs(d(3 * v + 2))
                                          : d.segment<3>(3 * v).norm();
  };
  double s = 0;
  if (!verts) {
    for (int v = 0; v < V; ++v) s += one(v);
    return V == 0 ? 0.0 : 10.0 * s / V;
  }
  for (int v : *verts) s += one(v);
  return verts->empty() ? 0.0 : 10.0 * s / verts->size();
}

double StudyVariant::median_drags() const {
  if (drags.empty()) return 0;
  std::vector<int> d = drags;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

double StudyVariant::reached_within(int n) const {
  if (drags.empty()) return 0;
  return static_cast<double>(std::count_if(drags.begin(), drags.end(), [&](int d) { return d <= n; })) / drags.size();
}

Eigen::VectorXd half_and_half(const std::vector<std::string>& names, const Eigen::VectorXd& left,
                              const Eigen::VectorXd& right) {
  if (left.size() != static_cast<Eigen::Index>(names.size()) || right.size() != left.size())
    throw InvalidInput("study: weights of the two halves do not match the kit's expressions");
  Eigen::VectorXd w = left;
  for (size_t e = 0; e < names.size(); ++e)
    if (ends_with(names[e], "_R")) w(e) = right(e);
  return w;
}

RegionBound fewest_regions(const Layout& portrait, const Eigen::RowVectorXd& start, const Eigen::RowVectorXd& target,
                           const std::function<double(const Eigen::RowVectorXd&, const std::vector<int>&)>& error,
                           double bar) {
  const std::vector<std::string> regions = portrait.regions();
  const int R = static_cast<int>(regions.size());
  if (R > 16) throw InvalidInput("study: region bound: too many regions (" + std::to_string(R) + ")");
  if (start.size() != 2 * portrait.size() || target.size() != start.size())
    throw InvalidInput("study: region bound: portraits must have " + std::to_string(portrait.size()) + " points");
  // Units: a region and its mirror (left_X, right_X) count once.
  std::vector<int> unit(R);
  for (int r = 0; r < R; ++r) {
    unit[r] = r;
    const std::string& n = regions[r];
    if (n.rfind("right_", 0) == 0) {
      const auto m = std::find(regions.begin(), regions.end(), "left_" + n.substr(6));
      if (m != regions.end()) unit[r] = static_cast<int>(m - regions.begin());
    }
  }
  RegionBound best{R + 1, R + 1};
  for (int mask = 0; mask < (1 << R); ++mask) {
    int count = 0;
    std::set<int> units;
    Eigen::RowVectorXd q = start;
    std::vector<int> pl;
    for (int r = 0; r < R; ++r)
      if (mask >> r & 1) {
        ++count;
        units.insert(unit[r]);
        for (int p : portrait.in_region(regions[r])) {
          q.segment<2>(2 * p) = target.segment<2>(2 * p);
          pl.push_back(p);
        }
      }
    if (count >= best.regions && static_cast<int>(units.size()) >= best.units) continue;
    std::sort(pl.begin(), pl.end());
    if (error(q, pl) > bar) continue;
    best.regions = std::min(best.regions, count);
    best.units = std::min(best.units, static_cast<int>(units.size()));
  }
  return best;
}

std::vector<StudyVariant> run_study(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                                    const MotionFrames& frames, const StudyOptions& opt,
                                    const std::function<void(const std::string&)>& log) {
  const int nF = kit.face_region_size();
  const std::vector<int> face = kit.face_region();
  const Eigen::MatrixXd B = kit.expression_basis(face);
  const std::vector<std::string>& names = kit.expression_names();
  // Mean face-region vertex error (mm) between two weight vectors (over `verts`, default all): B is linear.
  auto face_error = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b, const std::vector<int>* verts = nullptr,
                        FaceErrorPart part = FaceErrorPart::All) { return face_area_error_mm(B, a, b, verts, part); };
  auto wants = [&](const std::string& p) {
    return std::find(opt.protocols.begin(), opt.protocols.end(), p) != opt.protocols.end();
  };
  auto plans_of = [](const std::string& u) { return u == "lookahead" || u == "ghost-lookahead"; };
  if (opt.user != "portrait" && opt.user != "ghost" && !plans_of(opt.user))
    throw InvalidInput("study: unknown user '" + opt.user + "' (portrait, ghost, lookahead or ghost-lookahead)");
  if (opt.region_order != "layout" && opt.region_order != "ghost")
    throw InvalidInput("study: unknown region order '" + opt.region_order + "' (layout or ghost)");
  for (const auto& p : opt.protocols)
    if (p != "basic" && p != "regions" && p != "asymmetric")
      throw InvalidInput("study: unknown protocol '" + p + "' (basic, regions, asymmetric)");
  if (opt.max_drags < 1) throw InvalidInput("study: max drags must be >= 1");
  std::vector<StudyVariant> vs;
  if (wants("basic"))
    for (int i = 0; i < 4; ++i) {
      StudyVariant v;
      v.protocol = "basic";
      v.propagation = i % 2;
      v.library_start = i / 2;
      v.name = std::string(i % 2 ? "propagation on" : "propagation off") + (i / 2 ? ", from library" : ", from neutral");
      vs.push_back(v);
    }
  if (wants("basic")) {  // the same start with the parts left free: what pinning library parts costs
    StudyVariant v;
    v.protocol = "basic";
    v.propagation = true;
    v.library_start = true;
    v.pin_library = false;
    v.name = "propagation on, from library, parts not pinned";
    vs.push_back(v);
  }
  // The regions and asymmetric protocols: StudyOptions::user's row, and with beam_width > 0 the
  // ghost-lookahead user's too (the user the basic protocol's ≤ 5 drags is measured on).
  for (const char* protocol : {"regions", "asymmetric"}) {
    if (!wants(protocol)) continue;
    std::vector<std::string> users = {opt.user};
    if (opt.beam_width > 0 && opt.user != "ghost-lookahead") users.push_back("ghost-lookahead");
    for (const std::string& u : users) {
      StudyVariant v;
      v.protocol = protocol;
      v.propagation = true;
      v.user = u;
      v.name = std::string(v.protocol == "regions" ? "regions one after another, pinned" : "asymmetric targets (left/right of two frames)") +
               (u == opt.user ? "" : ", " + u + " user");
      vs.push_back(v);
    }
  }
  for (auto& v : vs) v.mean_error_after.assign(opt.max_drags + 1, 0.0);
  for (auto& v : vs)
    if (v.user.empty()) v.user = opt.user;
  for (auto& v : vs) v.region_names = portrait.regions();
  const int num_takes = static_cast<int>(frames.take_names.size());
  if (num_takes < 2) throw InvalidInput("study: needs at least 2 takes");
  // The face area of each layout region: face-region vertices nearest (at rest) to its points
  // and within 1 cm of one (the skin the region's strokes draw; not the cheeks or chin beyond).
  const std::vector<std::string> regions = portrait.regions();
  std::vector<std::vector<int>> area(regions.size());
  {
    const Eigen::MatrixXd& V = kit.neutral().V;
    const std::vector<int> pv = portrait.vertices();
    for (int v = 0; v < nF; ++v) {
      int best = 0;
      double bd = 1e300;
      for (int p = 0; p < portrait.size(); ++p) {
        const double d = (V.row(v) - V.row(pv[p])).squaredNorm();
        if (d < bd) bd = d, best = p;
      }
      if (bd > 1.0) continue;
      const auto r = std::find(regions.begin(), regions.end(), portrait.points[best].region) - regions.begin();
      area[r].push_back(v);
    }
  }
  std::vector<int> all_points(portrait.size());
  for (int p = 0; p < portrait.size(); ++p) all_points[p] = p;
  int total = 0;
  for (int t = 0; t < num_takes; ++t) {
    const MotionFrames test = frames.select_take(t, true);
    const int want = opt.targets / num_takes + (t < opt.targets % num_takes);
    if (want == 0 || test.size() == 0) continue;
    const Database db = build_database(kit, markers, portrait, frames.select_take(t, false));
    RefineOptions ropt = opt.refine;
    if (opt.hold_pinned > 0) ropt.hold_weight = opt.hold_pinned;
    const PortraitSolver solver(db, kit, opt.solver, ropt);
    PropagationModel prop = db.propagation;
    if (!opt.scope.empty()) prop.options.scope = parse_scope(opt.scope);
    if (opt.drag_noise_cm >= 0) prop.options.drag_noise_cm = opt.drag_noise_cm;
    prop.options.bounded = opt.prop_bounded;
    prop.options.link_leaves = opt.link_lips;
    prop.options.local_link_from = opt.local_link ? PropagationOptions{}.local_link_from : std::vector<std::string>{};
    prop.options.local_link_from_middle =
        opt.local_link && opt.local_link_middle ? PropagationOptions{}.local_link_from_middle : std::vector<std::string>{};
    prop.options.local_link_hold = opt.local_link_hold;
    prop.options.local_other_side = opt.local_other_side;
    const RefineSolver& model = solver.refiner();
    // What a drag does with propagation on (StudyOptions::local_frames: the local prediction).
    auto propagate = [&](const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to, const std::vector<int>& moving,
                         const std::vector<int>& pins) {
      return opt.local_frames > 0
                 ? prop.propagate_local(db.frames.portraits, opt.local_frames, opt.local_noise_cm, from, to, moving, pins)
                 : prop.propagate(from, to, moving, pins);
    };
    // The studio's solve: with propagation off the rest of each edited region is stale; with it
    // on, the points propagation moved are predicted (RefineSolver::solve).
    // The points the solver takes as the user's: placed, less those only held (pin_holds_only).
    auto solver_placed = [](const Posed& s) {
      std::vector<int> out;
      for (int p : s.placed)
        if (std::find(s.held.begin(), s.held.end(), p) == s.held.end()) out.push_back(p);
      return out;
    };
    // StudyOptions::hold_pinned: the points the solver places outside the regions of `moving`, held
    // where the solve before (`st`) put their face (the mouth's at hold_lips of the weight).
    auto hold_of = [&](const Posed& st, const std::vector<int>& placed, const std::vector<int>& moving) {
      FaceHold h;
      if (opt.hold_pinned <= 0 || st.w.size() == 0) return h;
      for (int p : placed) {
        const std::string& r = portrait.points[p].region;
        const bool lip = r == "upper_lip" || r == "lower_lip";
        if ((lip && opt.hold_lips <= 0) ||
            std::any_of(moving.begin(), moving.end(), [&](int m) { return portrait.points[m].region == r; }))
          continue;
        h.points.push_back(p);
        if (opt.hold_lips != 1) h.scale.push_back(lip ? opt.hold_lips : 1.0);
      }
      if (!h.points.empty()) h.weights = {st.w};
      return h;
    };
    auto solve_posed = [&](const Posed& s, bool propagation, const FaceHold& hold = {}) {
      const std::vector<int> placed = solver_placed(s);
      std::vector<int> pred;
      for (int p : s.predicted)
        if (std::find(placed.begin(), placed.end(), p) == placed.end()) pred.push_back(p);
      return Eigen::VectorXd(
          solver.solve(s.cur, placed, propagation ? std::vector<int>{} : stale_points(portrait, placed), pred, hold)
              .expression.transpose());
    };
    // One drag as the studio does it, for every user and every drag a planning user tries: the
    // drag (propagated or not), its points placed, the points still predicted (every earlier
    // drag's still where its propagation put them, as the studio keeps them, predicted_after_drag;
    // without keep_predicted only the last drag's), the solve.
    auto drag_step = [&](const Posed& st, const Drag& g, bool propagation) {
      Posed n;
      n.cur = propagation ? propagate(st.cur, g.to, g.moving, g.pins) : move_points(st.cur, g.to, g.moving);
      n.placed = st.placed;
      for (int m : g.moving)
        if (std::find(n.placed.begin(), n.placed.end(), m) == n.placed.end()) n.placed.push_back(m);
      for (int p : st.held)
        if (std::find(g.moving.begin(), g.moving.end(), p) == g.moving.end()) n.held.push_back(p);
      if (propagation)
        n.predicted =
            predicted_after_drag(st.cur, n.cur, solver_placed(n), opt.keep_predicted ? st.predicted : std::vector<int>{});
      n.hold = hold_of(st, solver_placed(n), g.moving);
      n.w = solve_posed(n, propagation, n.hold);
      return n;
    };
    if (log) log("held out " + frames.take_names[t] + ": " + std::to_string(want) + " targets");
    for (int j = 0; j < want; ++j) {
      const int row = static_cast<int>((static_cast<long>(j) * test.size() + test.size() / 2) / want) % test.size();
      for (auto& v : vs) {
        // The target: a real frame, or (asymmetric) the left half of it and the right half of
        // a frame half the take away, posed on the kit (its exact portrait).
        Eigen::VectorXd w_true = test.weights.row(row).transpose();
        Eigen::RowVectorXd target = test.portraits.row(row);
        if (v.protocol == "asymmetric") {
          const int other = (row + test.size() / 2) % test.size();
          w_true = half_and_half(names, w_true, test.weights.row(other).transpose());
          target = model.portrait_of_weights(w_true);
          double a = 0;
          for (size_t e = 0; e < names.size(); ++e)
            if (ends_with(names[e], "_L")) {
              const auto r = std::find(names.begin(), names.end(), names[e].substr(0, names[e].size() - 2) + "_R");
              if (r != names.end()) a += std::abs(w_true(e) - w_true(r - names.begin()));
            }
          v.target_asymmetry.push_back(a);
        }
        const Eigen::VectorXd w_floor = solver.solve(target, all_points).expression.transpose();
        const double floor = face_error(w_floor, w_true);
        v.floor_mm.push_back(floor);
        if (opt.region_bound && ((v.protocol == "basic" && v.propagation && !v.library_start) || v.protocol == "asymmetric")) {
          const RegionBound b = fewest_regions(
              portrait, db.neutral_portrait, target,
              [&](const Eigen::RowVectorXd& q, const std::vector<int>& pl) {
                return face_error(solver.solve(q, pl).expression.transpose(), w_true);
              },
              floor + opt.tolerance_mm);
          v.regions_needed.push_back(b.regions);
          v.region_units_needed.push_back(b.units);
        }
        if (opt.beam_width > 0 && v.protocol == "basic" && v.propagation && !v.library_start) {
          // The trying user (StudyOptions::beam_width): from each of the beam_width best-looking
          // states it tries every drag (and takes it back), judged by the ghost as ghost-lookahead
          // judges one; it keeps the beam_width best, one per set of placed points, and is at the
          // best-looking of them. Width 1 is the ghost-lookahead user exactly.
          std::vector<Posed> beam(1);
          beam[0].cur = db.neutral_portrait;
          beam[0].w = solver.solve(beam[0].cur, {}, {}, {}).expression.transpose();
          double err = face_error(beam[0].w, w_true);
          v.mean_error_after[0] += err;
          int used = err <= floor + opt.tolerance_mm ? 0 : -1;
          for (int d = 1; d <= opt.max_drags; ++d) {
            if (used >= 0) {
              v.mean_error_after[d] += err;
              continue;
            }
            std::vector<Posed> next;
            for (const Posed& st : beam)
              for (int q = 0; q < db.num_points(); ++q) {
                if ((st.cur.segment<2>(2 * q) - target.segment<2>(2 * q)).norm() <= 1e-3) continue;
                for (const Drag& g : drags_of_point(portrait, st.cur, target, st.placed, q, opt.symmetric,
                                                    opt.symmetric_cm, opt.try_symmetric_cm)) {
                  Posed n = drag_step(st, g, true);
                  n.seen = (model.portrait_of_weights(n.w) - target).squaredNorm();
                  next.push_back(std::move(n));
                }
              }
            if (next.empty()) {
              v.mean_error_after[d] += err;
              continue;
            }
            std::stable_sort(next.begin(), next.end(), [](const Posed& a, const Posed& b) { return a.seen < b.seen; });
            beam.clear();
            std::set<std::vector<int>> sets;
            for (Posed& n : next) {
              if (static_cast<int>(beam.size()) >= opt.beam_width) break;
              std::vector<int> key = n.placed;
              std::sort(key.begin(), key.end());
              if (!sets.insert(key).second) continue;
              beam.push_back(std::move(n));
            }
            err = face_error(beam[0].w, w_true);
            v.mean_error_after[d] += err;
            if (err <= floor + opt.tolerance_mm) used = d;
          }
          if (used < 0) used = opt.max_drags + 1;
          v.drags.push_back(used);
          v.successes += used <= opt.max_drags;
          continue;
        }
        const bool plans = plans_of(v.user);
        Posed s;
        s.cur = db.neutral_portrait;
        Eigen::RowVectorXd& cur = s.cur;
        std::vector<int>& placed = s.placed;  // points the user has put on target: pinned in propagation and in the solve
        std::vector<char> user_placed(portrait.size(), 0);  // placed by a drag (not by a library click)
        std::set<std::string> library_pinned;  // regions a library click pinned, not yet released
        if (v.library_start)  // one click per category: the component closest to the target, placed by its anchors
          for (int c = 0; c < static_cast<int>(db.library.categories.size()); ++c) {
            int best = 0;
            double best_e = 1e300;
            for (int k = 0; k < db.library.categories[c].centres.rows(); ++k) {
              const double e = (db.library.place(cur, c, k, db.neutral_portrait, portrait) - target).squaredNorm();
              if (e < best_e) best_e = e, best = k;
            }
            cur = db.library.place(cur, c, best, db.neutral_portrait, portrait);
            // A part placed by a click is pinned, as the studio does.
            for (int p : db.library.categories[c].points)
              if (v.pin_library && std::find(placed.begin(), placed.end(), p) == placed.end()) {
                placed.push_back(p);
                library_pinned.insert(portrait.points[p].region);
              }
          }
        auto solve_now = [&] { return solve_posed(s, v.propagation, hold_of(s, solver_placed(s), {})); };
        std::vector<Eigen::Vector2d> placed_at(portrait.size());
        for (int p : placed) placed_at[p] = cur.segment<2>(2 * p).transpose();
        Eigen::VectorXd w = solve_now();
        s.w = w;
        double err = face_error(w, w_true);
        v.mean_error_after[0] += err;
        int used = err <= floor + opt.tolerance_mm ? 0 : -1;
        // The regions protocol: the order the user edits in, and what each region looked like when done.
        std::vector<int> queue;
        std::vector<std::pair<int, Eigen::VectorXd>> done;  // (region, weights when it was finished)
        std::vector<Eigen::RowVectorXd> done_portrait;  // the edited portrait when it was finished
        std::vector<Eigen::VectorXd> done_pinned;  // the weights after its pin (pin_done_regions), else when finished
        double pinned_moved = 0;
        std::vector<int> remaining(regions.size());  // regions not yet done
        for (size_t r = 0; r < regions.size(); ++r) remaining[r] = static_cast<int>(r);
        int region_i = -1;  // the region being edited
        // StudyOptions::region_order: the next region, the layout's next or where the ghost is farthest off.
        auto next_region = [&] {
          if (opt.region_order == "layout") return remaining.front();
          const Eigen::RowVectorXd ghost = model.portrait_of_weights(w);
          int best = remaining.front();
          double best_e = -1;
          for (int r : remaining) {
            double e = 0;
            for (int p : portrait.in_region(regions[r])) e += (ghost.segment<2>(2 * p) - target.segment<2>(2 * p)).squaredNorm();
            if (e > best_e) best_e = e, best = r;
          }
          return best;
        };
        // StudyVariant::drags_by_region, gain_by_region_mm: an action in region r, counted until the bar.
        std::vector<int> by_region(regions.size(), 0);
        std::vector<double> gain(regions.size(), 0.0);
        auto count_action = [&](const std::string& region, double before) {
          if (used >= 0) return;
          const auto r = std::find(regions.begin(), regions.end(), region) - regions.begin();
          by_region[r]++;
          gain[r] += before - err;
        };
        for (int d = 1; d <= opt.max_drags; ++d) {
          if (used >= 0 && v.protocol != "regions") {  // done: the error stays where it ended
            v.mean_error_after[d] += err;
            continue;
          }
          int pick = -1;
          if (v.protocol == "regions") {
            // The current region's points not yet on target, worst first; a region is done when
            // every point of it is within region_done_cm of its target.
            queue.clear();
            std::vector<int> to_pin;  // StudyOptions::pin_done_regions: the done region's points not yet placed
            while (region_i >= 0 || !remaining.empty()) {
              if (region_i < 0) region_i = next_region();
              for (int p : portrait.in_region(regions[region_i]))
                if ((cur.segment<2>(2 * p) - target.segment<2>(2 * p)).norm() > opt.region_done_cm) queue.push_back(p);
              if (!queue.empty()) break;
              done.emplace_back(region_i, w);
              done_portrait.push_back(cur);
              done_pinned.push_back(w);
              remaining.erase(std::find(remaining.begin(), remaining.end(), region_i));
              if (opt.pin_done_regions && !remaining.empty())
                for (int p : portrait.in_region(regions[region_i]))
                  for (int h : handle_of(portrait, p))
                    if (std::find(placed.begin(), placed.end(), h) == placed.end() &&
                        std::find(to_pin.begin(), to_pin.end(), h) == to_pin.end())
                      to_pin.push_back(h);
              region_i = -1;
              if (!to_pin.empty()) break;
            }
            if (!to_pin.empty()) {  // "Pin region": one action; the solve takes them as placed
              for (int p : to_pin) {
                placed.push_back(p);
                if (opt.pin_holds_only) s.held.push_back(p);
                placed_at[p] = cur.segment<2>(2 * p).transpose();
              }
              w = solve_now();
              s.w = w;
              done_pinned.back() = w;
              const double before = err;
              err = face_error(w, w_true);
              count_action(portrait.points[to_pin[0]].region, before);
              v.mean_error_after[d] += err;
              if (used < 0 && err <= floor + opt.tolerance_mm) used = d;
              continue;
            }
            if (queue.empty()) {  // every region done
              v.mean_error_after[d] += err;
              continue;
            }
          }
          // What the user looks at: the edited portrait, or the ghost (the posed face's portrait).
          const Eigen::RowVectorXd seen = v.user == "ghost" ? model.portrait_of_weights(w) : cur;
          std::vector<int> all;
          if (v.protocol != "regions")
            for (int p = 0; p < db.num_points(); ++p)
              if ((cur.segment<2>(2 * p) - target.segment<2>(2 * p)).norm() > 1e-3) all.push_back(p);
          // The regions protocol edits one region at a time: no Symmetric there.
          auto drag_of = [&](int q) {
            return drag_onto_target(portrait, cur, target, placed, q, opt.symmetric && v.protocol != "regions",
                                    opt.symmetric_cm);
          };
          auto after = [&](const Drag& g) {
            return Eigen::RowVectorXd(v.propagation ? propagate(cur, g.to, g.moving, g.pins)
                                                    : move_points(cur, g.to, g.moving));
          };
          double best_e = plans ? 1e300 : -1;
          Drag planned;
          for (int p : v.protocol == "regions" ? queue : all) {
            if (plans) {
              // The drag whose result (as the studio shows it live, propagated) is closest to the target
              // portrait; "ghost-lookahead": whose solved face's own portrait (the studio's ghost, drawn
              // live) is closest to it.
              for (const Drag& g : drags_of_point(portrait, cur, target, placed, p, opt.symmetric && v.protocol != "regions",
                                                  opt.symmetric_cm, opt.try_symmetric_cm)) {
                const Eigen::RowVectorXd res = after(g);
                double e = 0;
                if (v.user == "lookahead") {
                  e = (res - target).squaredNorm();
                } else {
                  const Eigen::VectorXd wq = drag_step(s, g, v.propagation).w;
                  e = (model.portrait_of_weights(wq) - target).squaredNorm();
                }
                if (e < best_e) best_e = e, pick = p, planned = g;
              }
              continue;
            }
            const double e = (seen.segment<2>(2 * p) - target.segment<2>(2 * p)).squaredNorm();
            if (e > best_e) best_e = e, pick = p;
          }
          if (pick < 0) {  // every point on target already
            v.mean_error_after[d] += err;
            continue;
          }
          // A region a library click pinned: the user releases it before editing it (one action).
          const std::string& region = portrait.points[pick].region;
          auto trace = [&](const std::string& what) {
            if (!opt.trace || !log) return;
            char b[512];
            std::snprintf(b, sizeof b, "trace %s | %s | target %d | action %d | %s | %s | error %.3f mm (floor %.3f)",
                          v.protocol.c_str(), v.user.c_str(), total, d, what.c_str(), region.c_str(), err, floor);
            log(b);
          };
          if (opt.release_library && library_pinned.count(region)) {
            library_pinned.erase(region);
            std::vector<int> keep;
            for (int p : placed)
              if (portrait.points[p].region != region || user_placed[p]) keep.push_back(p);
            placed = keep;
            w = solve_now();
            s.w = w;
            const double before = err;
            err = face_error(w, w_true);
            count_action(region, before);
            trace("release");
            v.mean_error_after[d] += err;
            if (used < 0 && err <= floor + opt.tolerance_mm) used = d;
            continue;
          }
          const Drag g = plans ? planned : drag_of(pick);
          for (int p : g.moving) user_placed[p] = 1;
          s = drag_step(s, g, v.propagation);
          for (int p : g.moving) placed_at[p] = g.to.segment<2>(2 * p).transpose();
          for (int p : g.pins) pinned_moved = std::max(pinned_moved, 10.0 * (cur.segment<2>(2 * p).transpose() - placed_at[p]).norm());
          w = s.w;
          const double before = err;
          err = face_error(w, w_true);
          count_action(region, before);
          if (opt.trace) {
            std::string what = "drag of";
            for (int p : g.moving) what += " " + portrait.points[p].name;
            trace(what);
          }
          v.mean_error_after[d] += err;
          if (used < 0 && err <= floor + opt.tolerance_mm) used = d;
        }
        if (v.protocol == "regions") {
          // How far a later edit takes an earlier region away from its target: the rise of that
          // region's error (its face area in 3D; its points in the posed face's own portrait, 2D)
          // from when the region was done to the last solve. Moving closer counts as 0.
          double most = 0, most2 = 0, points_moved = 0, from_pin = 0, plane = 0, depth = 0, over_floor = 0, held = 0;
          const Eigen::RowVectorXd ghost = model.portrait_of_weights(w);
          for (size_t k = 0; k < done.size(); ++k) {
            const int r = done[k].first;
            const double e_then = face_error(done[k].second, w_true, &area[r]), e_now = face_error(w, w_true, &area[r]);
            most = std::max(most, e_now - e_then);
            for (auto [part, out] : {std::pair{FaceErrorPart::Plane, &plane}, std::pair{FaceErrorPart::Depth, &depth}})
              *out = std::max(*out, face_error(w, w_true, &area[r], part) - face_error(done[k].second, w_true, &area[r], part));
            over_floor = std::max(over_floor, e_now - std::max(e_then, face_error(w_floor, w_true, &area[r])));
            // The last solve with the region's points where they were when it was done.
            Posed back = s;
            for (int p : portrait.in_region(regions[r])) back.cur.segment<2>(2 * p) = done_portrait[k].segment<2>(2 * p);
            held = std::max(held, face_error(solve_posed(back, v.propagation, back.hold), w_true, &area[r]) - e_then);
            from_pin = std::max(from_pin, face_error(w, w_true, &area[r]) - face_error(done_pinned[k], w_true, &area[r]));
            const Eigen::RowVectorXd then = model.portrait_of_weights(done[k].second);
            const std::vector<int> pts = portrait.in_region(regions[r]);
            double g_now = 0, g_then = 0;
            for (int p : pts) {
              g_now += 10.0 * (ghost.segment<2>(2 * p) - target.segment<2>(2 * p)).norm();
              g_then += 10.0 * (then.segment<2>(2 * p) - target.segment<2>(2 * p)).norm();
            }
            most2 = std::max(most2, (g_now - g_then) / std::max<size_t>(1, pts.size()));
            for (int p : pts) points_moved = std::max(points_moved, 10.0 * (cur - done_portrait[k]).segment<2>(2 * p).norm());
          }
          v.earlier_region_plane_mm.push_back(plane);
          v.earlier_region_depth_mm.push_back(depth);
          v.earlier_region_over_floor_mm.push_back(over_floor);
          v.earlier_region_held_mm.push_back(held);
          v.earlier_points_moved_mm.push_back(points_moved);
          v.earlier_region_from_pin_mm.push_back(from_pin);
          v.earlier_region_mm.push_back(most);
          v.earlier_region_2d_mm.push_back(most2);
          v.pinned_moved_mm.push_back(pinned_moved);
        }
        if (v.protocol == "asymmetric") {
          double a = 0;
          for (size_t e = 0; e < names.size(); ++e)
            if (ends_with(names[e], "_L")) {
              const auto r = std::find(names.begin(), names.end(), names[e].substr(0, names[e].size() - 2) + "_R");
              if (r != names.end()) a += std::abs(w(e) - w(r - names.begin()));
            }
          v.solved_asymmetry.push_back(a);
        }
        if (used < 0) used = opt.max_drags + 1;
        v.drags.push_back(used);
        v.successes += used <= opt.max_drags;
        v.drags_by_region.push_back(by_region);
        v.gain_by_region_mm.push_back(gain);
      }
      ++total;
    }
  }
  for (auto& v : vs)
    for (double& e : v.mean_error_after) e /= std::max(1, total);
  return vs;
}

std::string study_markdown(const std::vector<StudyVariant>& vs) {
  std::ostringstream o;
  char buf[1024];
  o << "| variant | targets | median drags | success rate | within 5 drags | floor (mm, mean) | mean error at start (mm) | after 5 | "
       "after 10 | after last |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : vs) {
    const auto& e = v.mean_error_after;
    auto at = [&](size_t d) { return e.empty() ? 0.0 : e[std::min(d, e.size() - 1)]; };
    double fl = 0;
    for (double f : v.floor_mm) fl += f / std::max<size_t>(1, v.floor_mm.size());
    std::snprintf(buf, sizeof buf, "| %s | %zu | %.0f%s | %.0f%% | %.0f%% | %.3f | %.3f | %.3f | %.3f | %.3f |\n", v.name.c_str(),
                  v.drags.size(), v.median_drags(), v.median_drags() + 1 > e.size() ? " (>max)" : "",
                  100 * v.success_rate(), 100 * v.reached_within(5), fl, at(0), at(5), at(10), at(e.size() - 1));
    o << buf;
  }
  for (const auto& v : vs) {
    if (v.protocol == "regions" && !v.earlier_region_mm.empty()) {
      double mx = 0, pin = 0, ok = 0, mx2 = 0, ok2 = 0;
      for (double x : v.earlier_region_mm) mx = std::max(mx, x), ok += x <= 0.1;
      for (double x : v.earlier_region_2d_mm) mx2 = std::max(mx2, x), ok2 += x <= 0.1;
      for (double x : v.pinned_moved_mm) pin = std::max(pin, x);
      double pts_moved = 0;
      for (double x : v.earlier_points_moved_mm) pts_moved = std::max(pts_moved, x);
      double mx3 = 0, ok3 = 0;
      for (double x : v.earlier_region_from_pin_mm) mx3 = std::max(mx3, x), ok3 += x <= 0.1;
      std::snprintf(buf, sizeof buf,
                    "\nregions one after another (%s): how far later edits take a region that was done away from its "
                    "target — the posed face's own portrait at its points %.3f mm (median over targets of the worst "
                    "region), %.3f mm at most, %.0f%% of targets within 0.1 mm; its face area (vertices within 1 cm) "
                    "%.3f mm, %.3f mm at most, %.0f%% within 0.1 mm; pinned points moved %.4f mm at most (2D); an earlier region's points in the edited "
                    "portrait %.3f mm at most; the face area from the region's pin (the same without pins) %.3f mm at most, "
                    "%.0f%% within 0.1 mm\n",
                    v.name.c_str(), median_of(v.earlier_region_2d_mm), mx2, 100 * ok2 / v.earlier_region_2d_mm.size(),
                    median_of(v.earlier_region_mm), mx, 100 * ok / v.earlier_region_mm.size(), pin, pts_moved, mx3,
                    100 * ok3 / std::max<size_t>(1, v.earlier_region_from_pin_mm.size()));
      o << buf;
      auto summary = [](const std::vector<double>& x) {
        double m = 0, ok = 0;
        for (double e : x) m = std::max(m, e), ok += e <= 0.1;
        return std::pair{m, 100 * ok / std::max<size_t>(1, x.size())};
      };
      const auto pl = summary(v.earlier_region_plane_mm), de = summary(v.earlier_region_depth_mm),
                 fl = summary(v.earlier_region_over_floor_mm), he = summary(v.earlier_region_held_mm);
      std::snprintf(buf, sizeof buf,
                    "\nthe face area's rise split: in the image plane (what a frontal drawing shows) %.3f mm at most, "
                    "%.0f%% within 0.1 mm; in depth %.3f mm at most, %.0f%% within 0.1 mm; past the solver's own error "
                    "there (the floor's solve) %.3f mm at most, %.0f%% within 0.1 mm; with the region's points put back "
                    "where they were when done (what the solve alone does; not a split of the rise) %.3f mm at most, %.0f%% "
                    "within 0.1 mm\n",
                    pl.first, pl.second, de.first, de.second, fl.first, fl.second, he.first, he.second);
      o << buf;
    }
    if (!v.regions_needed.empty()) {
      std::vector<double> r(v.regions_needed.begin(), v.regions_needed.end()),
          u(v.region_units_needed.begin(), v.region_units_needed.end());
      auto within = [](const std::vector<int>& x, int n) {
        return 100.0 * std::count_if(x.begin(), x.end(), [&](int c) { return c <= n; }) / x.size();
      };
      std::snprintf(buf, sizeof buf,
                    "\n%s: the fewest regions that, every point placed exactly and the rest left neutral, reach the "
                    "bar: median %.0f (%.0f%% of targets within 5), %.0f counting a left/right pair once (%.0f%% within 5)\n",
                    v.name.c_str(), median_of(r), within(v.regions_needed, 5), median_of(u),
                    within(v.region_units_needed, 5));
      o << buf;
    }
    if (v.protocol != "basic" && !v.drags_by_region.empty()) {
      // Where the actions go until the bar: the mean per target of each region's count, and the face
      // error those actions took off.
      o << "\n" << v.name << ": actions until the bar by region, mean per target (the face error they took off, mm):";
      const double n = static_cast<double>(v.drags_by_region.size());
      for (size_t r = 0; r < v.region_names.size(); ++r) {
        double c = 0, g = 0;
        for (size_t t = 0; t < v.drags_by_region.size(); ++t) c += v.drags_by_region[t][r], g += v.gain_by_region_mm[t][r];
        std::snprintf(buf, sizeof buf, "%s %s %.1f (%.3f)", r ? "," : "", v.region_names[r].c_str(), c / n, g / n);
        o << buf;
      }
      o << "\n";
    }
    if (v.protocol == "asymmetric" && !v.solved_asymmetry.empty()) {
      std::snprintf(buf, sizeof buf,
                    "\nasymmetric targets: sum of |L − R| over the kit's pairs, target %.2f, last solve %.2f (medians)\n",
                    median_of(v.target_asymmetry), median_of(v.solved_asymmetry));
      o << buf;
    }
  }
  return o.str();
}

std::string study_json(const std::vector<StudyVariant>& vs) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& v : vs)
    j.push_back({{"variant", v.name},
                 {"protocol", v.protocol},
                 {"user", v.user},
                 {"drags", v.drags},
                 {"mean_error_after_mm", v.mean_error_after},
                 {"floor_mm", v.floor_mm},
                 {"median_drags", v.median_drags()},
                 {"success_rate", v.success_rate()},
                 {"earlier_region_mm", v.earlier_region_mm},
                 {"earlier_region_2d_mm", v.earlier_region_2d_mm},
                 {"earlier_region_plane_mm", v.earlier_region_plane_mm},
                 {"earlier_region_depth_mm", v.earlier_region_depth_mm},
                 {"earlier_region_over_floor_mm", v.earlier_region_over_floor_mm},
                 {"earlier_region_held_mm", v.earlier_region_held_mm},
                 {"pinned_moved_mm", v.pinned_moved_mm},
                 {"earlier_points_moved_mm", v.earlier_points_moved_mm},
                 {"earlier_region_from_pin_mm", v.earlier_region_from_pin_mm},
                 {"target_asymmetry", v.target_asymmetry},
                 {"region_names", v.region_names},
                 {"drags_by_region", v.drags_by_region},
                 {"gain_by_region_mm", v.gain_by_region_mm},
                 {"solved_asymmetry", v.solved_asymmetry}});
  return j.dump(2);
}

}  // namespace mien
