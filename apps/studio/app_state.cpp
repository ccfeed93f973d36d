#include "app_state.h"

#include "character_panel.h"

#include <ostream>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "mien/core/errors.h"
#include "mien/draw/draw.h"
#include "mien/eval/probes.h"
#include "mien/anim/export.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"
#include "mien/io/obj.h"
#include "mien/poser/handles.h"
#include "mien/propagation/propagation.h"

namespace mien::studio {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void notify(AppState& s, std::string text, NoticeKind kind) {
  s.notice = std::move(text);
  s.notice_until = kind == NoticeKind::Progress ? std::numeric_limits<double>::infinity()
                                                : s.clock() + (kind == NoticeKind::Warning ? kWarningSeconds : kNoticeSeconds);
}

std::string shown_notice(const AppState& s) {
  if (s.notice.empty()) return {};
  // A job's progress shows while a job runs: its outcome replaces it, and a job that ended
  // without one (its result refused) leaves no stale "fitting ... ..." behind.
  if (std::isinf(s.notice_until)) return character_jobs_running(s) || photo_job_running(s) ? s.notice : std::string();
  return s.clock() < s.notice_until ? s.notice : std::string();
}

Eigen::Vector3f camera_eye(const Camera& c) {
  const Eigen::Vector3f dir(std::cos(c.pitch) * std::sin(c.yaw), std::sin(c.pitch), std::cos(c.pitch) * std::cos(c.yaw));
  return c.target + c.distance * dir;
}

Eigen::Matrix4f camera_matrix(const Camera& c, float aspect) {
  const Eigen::Vector3f eye = camera_eye(c);
  const Eigen::Vector3f f = (c.target - eye).normalized();
  Eigen::Vector3f up(0, 1, 0);
  Eigen::Vector3f r = f.cross(up);
  if (r.norm() < 1e-6f) r = Eigen::Vector3f(1, 0, 0);
  r.normalize();
  up = r.cross(f);
  Eigen::Matrix4f view = Eigen::Matrix4f::Identity();
  view.block<1, 3>(0, 0) = r.transpose();
  view.block<1, 3>(1, 0) = up.transpose();
  view.block<1, 3>(2, 0) = -f.transpose();
  view(0, 3) = -r.dot(eye);
  view(1, 3) = -up.dot(eye);
  view(2, 3) = f.dot(eye);
  const float n = std::max(0.5f, c.distance * 0.05f), fa = c.distance * 4 + 100;
  const float t = 1.0f / std::tan(c.fov_y / 2);
  Eigen::Matrix4f proj = Eigen::Matrix4f::Zero();
  proj(0, 0) = t / std::max(aspect, 1e-3f);
  proj(1, 1) = t;
  proj(2, 2) = (fa + n) / (n - fa);
  proj(2, 3) = 2 * fa * n / (n - fa);
  proj(3, 2) = -1;
  return proj * view;
}

Camera frame_box(const Camera& c, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float aspect) {
  Camera out = c;
  out.target = (lo + hi) / 2;
  const Eigen::Vector3f half = (hi - lo) / 2;
  const float t = std::tan(c.fov_y / 2);
  // Far enough that the box's width and height fit the view, seen from the front.
  const float d = std::max(half.y() / t, half.x() / (t * std::max(aspect, 1e-3f)));
  out.distance = 1.08f * d + half.z();
  return out;
}

std::vector<FaceSpec> identity_presets(const FaceKit& kit) {
  std::vector<FaceSpec> out{{"Default", {}}};
  const char* names[] = {"Ada", "Bo", "Cy", "Dee", "Eli", "Fay"};
  for (int i = 0; i < 6; ++i) {
    const Eigen::VectorXd c = random_identity(kit.num_identities(), 11 + 7 * i);
    out.push_back({names[i], std::vector<double>(c.data(), c.data() + c.size())});
  }
  return out;
}

FaceSpec random_face(AppState& s) {
  const unsigned seed = static_cast<unsigned>(s.next_seed++);
  const Eigen::VectorXd c = random_identity(s.kit->num_identities(), seed);
  return {"Random " + std::to_string(seed), std::vector<double>(c.data(), c.data() + c.size())};
}

void init_state(AppState& s, const Database& db, const FaceKit& kit) {
  s.db = &db;
  s.kit = &kit;
  s.poser = std::make_unique<Poser>(db, kit);
  // The studio holds a pinned region's whole face (Toggles::hold_pinned): with the jaw's skin under
  // a held point left free (RefineOptions::hold_free_mm, the study's regions protocol's choice) a
  // pinned smile's mouth moved more at the pin than unheld (1.156 against 1.131 mm; whole: 0.783).
  RefineOptions ro;
  ro.hold_free_mm = 0;
  s.solver = std::make_unique<PortraitSolver>(db, kit, SolverKind::Refine, ro);
  s.propagation = db.propagation;
  s.propagation.options.one_sided = PropagationOptions{}.one_sided;
  s.posed_specs.clear();
  s.doc = Document{};
  s.doc.portrait = db.neutral_portrait;
  s.doc.faces = {{"Default", {}}};
  s.selection.clear();
  s.undo_stack.clear();
  s.redo_stack.clear();
  sync_faces(s);
  requery(s);
}

void push_undo(AppState& s) {
  ++s.edits;
  s.undo_stack.push_back(s.doc);
  if (s.undo_stack.size() > kUndoLimit) s.undo_stack.erase(s.undo_stack.begin());
  s.redo_stack.clear();
}

bool undo(AppState& s) {
  if (s.undo_stack.empty()) return false;
  s.drag = Drag{};
  s.redo_stack.push_back(s.doc);
  Document d = std::move(s.undo_stack.back());
  s.undo_stack.pop_back();
  set_document(s, d);
  // A notice about the document (a library part "placed and pinned") would now describe a pose
  // that is gone: say what happened instead.
  notify(s, "undid an edit (Ctrl+Shift+Z redoes it)");
  return true;
}

bool redo(AppState& s) {
  if (s.redo_stack.empty()) return false;
  s.drag = Drag{};
  s.undo_stack.push_back(s.doc);
  Document d = std::move(s.redo_stack.back());
  s.redo_stack.pop_back();
  set_document(s, d);
  notify(s, "redid an edit (Ctrl+Z undoes it)");
  return true;
}

void set_document(AppState& s, const Document& d) {
  if (d.portrait.size() != 2 * s.db->num_points())
    throw InvalidInput("document portrait has " + std::to_string(d.portrait.size() / 2) + " points, the database " +
                       std::to_string(s.db->num_points()));
  s.doc = d;
  sync_faces(s);
  requery(s);
}

void sync_faces(AppState& s) {
  if (s.posed_specs == s.doc.faces) return;
  // Keep the common prefix (building a face's deformer is the expensive part).
  size_t keep = 0;
  while (keep < s.posed_specs.size() && keep < s.doc.faces.size() && s.posed_specs[keep] == s.doc.faces[keep]) ++keep;
  while (s.poser->faces().size() > keep) s.poser->remove_face(static_cast<int>(s.poser->faces().size()) - 1);
  s.posed_specs.resize(keep);
  for (size_t i = keep; i < s.doc.faces.size(); ++i) {
    const FaceSpec& f = s.doc.faces[i];
    if (!f.character.empty()) {  // a character: its rig was loaded or fitted before (character_panel)
      const auto it = s.character_rigs.find(f.character);
      if (it == s.character_rigs.end()) throw InvalidInput(f.character + ": character not loaded");
      // Named as the document names it (a session's saved name, not the file's stem).
      std::shared_ptr<const FaceRig> named = it->second;
      if (named->name != f.name) {
        auto copy = std::make_shared<FaceRig>(*named);
        copy->name = f.name;
        named = copy;
      }
      try {
        s.poser->add_rig(named);
      } catch (const SolverError&) {
        // Its markers have fewer than 4 distinct, non-coplanar positions (a broken rig file): no
        // marker deformer can be built, so it is posed by its blendshapes on either route.
        auto rig = std::make_shared<FaceRig>(*named);
        rig->markers.clear();
        it->second = rig;
        s.poser->add_rig(rig);
        notify(s, f.name + ": its markers are degenerate; posed by its blendshapes on either route", NoticeKind::Warning);
      }
      s.posed_specs.push_back(f);
      continue;
    }
    if (static_cast<int>(f.identity.size()) > s.kit->num_identities())
      throw InvalidInput("face '" + f.name + "' has " + std::to_string(f.identity.size()) +
                         " identity coefficients, the face kit " + std::to_string(s.kit->num_identities()));
    s.poser->add_face(f.name, Eigen::Map<const Eigen::VectorXd>(f.identity.data(), f.identity.size()));
    s.posed_specs.push_back(f);
  }
  ++s.poser_generation;
}

void drop_holds(AppState& s);  // the holds no longer in force ended (below)

void requery(AppState& s) {
  const auto t0 = std::chrono::steady_clock::now();
  s.solver->set_kind(s.doc.toggles.paper_solver ? SolverKind::Paper : SolverKind::Refine);
  // With propagation off, a pinned point's region stays behind where it was: stale, not evidence.
  // What propagation moved from the pinned points is no evidence of its own either (gaze).
  const std::vector<int> placed = placed_points(s);
  const std::vector<int> stale =
      s.doc.toggles.propagation ? std::vector<int>{} : stale_points(s.db->portrait_layout, placed);
  const std::vector<int> predicted = predicted_points(s);
  s.status.match = s.solver->solve(s.doc.portrait, placed, stale, predicted, face_hold(s));
  // The paper's blend takes no hold: its weights are not the face a later refine solve should keep.
  // Only Pin region adds a hold (pin_regions); a solve ends those no longer in force.
  drop_holds(s);
  s.status.query_ms = ms_since(t0);
  // The ghost: what the posed face itself draws (the kit's linear portrait of the weights).
  s.status.own_portrait = s.solver->refiner().portrait_of_weights(s.status.match.expression.transpose());
  double d = 0;
  for (int i = 0; i < s.db->num_points(); ++i)
    d += (s.status.own_portrait.segment<2>(2 * i) - s.doc.portrait.segment<2>(2 * i)).norm();
  s.status.own_distance_mm = 10.0 * d / std::max(1, s.db->num_points());
  s.poser->pose(s.status.match, s.doc.toggles.marker_deformer ? DeformerKind::Markers : DeformerKind::Blendshapes);
  s.status.update_ms = ms_since(t0);
  s.status.valid = true;
  s.update_log_ms.push_back(s.status.update_ms);
  ++s.pose_version;
}

namespace {
// Whether `h` is in force: its region's points all placed (placed_points: pinned, or released and
// not moved since, as the solver counts them), each where it was held.
bool holds(const AppState& s, const HeldRegion& h, const std::vector<int>& placed) {
  const std::vector<int> pts = s.db->portrait_layout.in_region(h.region);
  if (pts.empty() || h.at.size() != 2 * static_cast<Eigen::Index>(pts.size())) return false;
  for (size_t k = 0; k < pts.size(); ++k) {
    const int p = pts[k];
    if (!std::binary_search(placed.begin(), placed.end(), p) || 2 * p + 1 >= s.doc.portrait.size() ||
        s.doc.portrait(2 * p) != h.at(2 * k) || s.doc.portrait(2 * p + 1) != h.at(2 * k + 1))
      return false;
  }
  return true;
}
}  // namespace

void drop_holds(AppState& s) {
  const std::vector<int> placed = placed_points(s);
  std::erase_if(s.doc.held, [&](const HeldRegion& h) { return !holds(s, h, placed); });
}

FaceHold face_hold(const AppState& s) {
  FaceHold out;
  if (!s.doc.toggles.hold_pinned || s.doc.toggles.paper_solver) return out;
  const std::vector<int> placed = placed_points(s);
  for (const HeldRegion& h : s.doc.held) {
    if (h.weights.size() != s.kit->num_expressions() || !holds(s, h, placed)) continue;
    for (int p : s.db->portrait_layout.in_region(h.region)) {
      out.points.push_back(p);
      out.weights.push_back(h.weights);
    }
  }
  return out;
}

std::vector<std::string> refresh_holds(AppState& s, const Eigen::VectorXd& w) {
  std::vector<std::string> added;
  std::vector<HeldRegion> next;
  const std::vector<int> placed = placed_points(s);
  for (const HeldRegion& h : s.doc.held)
    if (holds(s, h, placed)) next.push_back(h);
  const Layout& L = s.db->portrait_layout;
  std::vector<std::string> regions;
  for (const auto& pt : L.points)
    if (!pt.region.empty() && std::find(regions.begin(), regions.end(), pt.region) == regions.end())
      regions.push_back(pt.region);
  for (const std::string& r : regions) {
    if (std::any_of(next.begin(), next.end(), [&](const HeldRegion& h) { return h.region == r; })) continue;
    const std::vector<int> pts = L.in_region(r);
    if (!std::all_of(pts.begin(), pts.end(),
                     [&](int p) { return std::binary_search(s.doc.pinned.begin(), s.doc.pinned.end(), p); }))
      continue;
    HeldRegion h{r, Eigen::RowVectorXd(2 * pts.size()), w};
    for (size_t k = 0; k < pts.size(); ++k) h.at.segment<2>(2 * k) = s.doc.portrait.segment<2>(2 * pts[k]);
    next.push_back(std::move(h));
    added.push_back(r);
  }
  s.doc.held = std::move(next);
  return added;
}

std::vector<int> placed_points(const AppState& s) {
  std::vector<int> out = s.doc.pinned;
  for (const auto& [i, at] : s.doc.released)
    if (2 * i + 1 < s.doc.portrait.size() && s.doc.portrait.segment<2>(2 * i).transpose() == at) out.push_back(i);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<int> predicted_points(const AppState& s) {
  std::vector<int> out;
  const std::vector<int> placed = placed_points(s);
  for (const auto& [i, at] : s.doc.predicted)
    if (2 * i + 1 < s.doc.portrait.size() && !std::binary_search(placed.begin(), placed.end(), i) &&
        s.doc.portrait.segment<2>(2 * i).transpose() == at)
      out.push_back(i);
  std::sort(out.begin(), out.end());
  return out;
}

Eigen::Vector2d point_on_screen(const AppState& s, int i) {
  return s.view.to_screen(s.doc.portrait(2 * i), s.doc.portrait(2 * i + 1));
}

int pick_point(const AppState& s, double px, double py, double radius_px) {
  int best = -1;
  double best_d = radius_px;
  for (int i = 0; i < s.db->num_points(); ++i) {
    const double d = (point_on_screen(s, i) - Eigen::Vector2d(px, py)).norm();
    if (d <= best_d) best_d = d, best = i;
  }
  return best;
}

std::vector<int> points_in_box(const AppState& s, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d lo = a.cwiseMin(b), hi = a.cwiseMax(b);
  std::vector<int> out;
  for (int i = 0; i < s.db->num_points(); ++i) {
    const Eigen::Vector2d p = point_on_screen(s, i);
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) out.push_back(i);
  }
  return out;
}

std::vector<int> moved_points(const AppState& s) {
  std::vector<int> out = s.selection;
  if (s.doc.toggles.symmetric)
    for (int i : s.selection)
      if (const int m = s.db->portrait_layout.points[i].mirror; m >= 0) out.push_back(m);  // −1: a point with no mirror
  // A mouth corner's two points are one handle (poser/handles.h): its partner moves too unless placed before.
  const std::vector<int>& before = s.drag.edited ? s.drag.start_pinned : s.doc.pinned;
  for (const HandlePartner& h : handle_partners(s.db->portrait_layout, out, before)) out.push_back(h.partner);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

Eigen::RowVectorXd moved_portrait(const AppState& s, const Eigen::RowVectorXd& from, const std::vector<int>& points,
                                  const Eigen::Vector2d& delta) {
  Eigen::RowVectorXd to = from;
  std::vector<char> done(s.db->num_points(), 0);
  std::vector<int> moved;
  auto move = [&](int i, double dx, double dy) {
    if (done[i]) return;
    done[i] = 1;
    moved.push_back(i);
    to(2 * i) = from(2 * i) + dx;
    to(2 * i + 1) = from(2 * i + 1) + dy;
  };
  for (int i : points) {
    const int m = s.db->portrait_layout.points[i].mirror;
    if (s.doc.toggles.symmetric && m == i) {
      move(i, 0, delta.y());  // a midline point stays on the midline
    } else {
      move(i, delta.x(), delta.y());
      if (s.doc.toggles.symmetric && m >= 0) move(m, -delta.x(), delta.y());
    }
  }
  HandleDrag h = with_handles(s.db->portrait_layout, from, to, moved, s.drag.edited ? s.drag.start_pinned : s.doc.pinned);  // a mouth corner's two points move as one
  to = std::move(h.to);
  moved = std::move(h.moved);
  if (s.doc.toggles.propagation && !s.propagation.empty() && !moved.empty()) {
    std::vector<int> pinned;  // points placed before stay put
    for (int p : s.doc.pinned)
      if (!std::binary_search(moved.begin(), moved.end(), p)) pinned.push_back(p);
    s.propagation.options.scope = s.doc.toggles.propagation_scope;
    if (s.doc.toggles.propagation_similar && s.db->frames.portraits.rows() >= 2)  // K is clamped to the frames there are
      return s.propagation.propagate_local(s.db->frames.portraits, kLocalFrames, kLocalNoiseCm, from, to, moved, pinned);
    return s.propagation.propagate(from, to, moved, pinned);
  }
  return to;
}

Eigen::Vector2d drag_on_paper(const AppState& s, const Eigen::Vector2d& d, double margin_px) {
  const Rect& c = s.view.canvas;
  const Eigen::RowVectorXd& from = s.drag.start_portrait.size() == s.doc.portrait.size() ? s.drag.start_portrait : s.doc.portrait;
  if (c.w <= 2 * margin_px || c.h <= 2 * margin_px || s.view.scale <= 0) return d;
  // Each point allows dx in [lo.x, hi.x] (a mirror moves by -dx) and dy in [lo.y, hi.y]; one
  // already off the paper (an older session, a library part) sets no bound, so 0 is always allowed.
  Eigen::Vector2d lo(-1e30, -1e30), hi(1e30, 1e30);
  auto allow = [&](int i, double sx) {
    const Eigen::Vector2d p = s.view.to_screen(from(2 * i), from(2 * i + 1));
    if (p.x() < c.x + margin_px || p.x() > c.x + c.w - margin_px || p.y() < c.y + margin_px ||
        p.y() > c.y + c.h - margin_px)
      return;
    double a = (c.x + margin_px - p.x()) * sx, b = (c.x + c.w - margin_px - p.x()) * sx;
    if (a > b) std::swap(a, b);
    lo.x() = std::max(lo.x(), a), hi.x() = std::min(hi.x(), b);
    lo.y() = std::max(lo.y(), c.y + margin_px - p.y()), hi.y() = std::min(hi.y(), c.y + c.h - margin_px - p.y());
  };
  for (int i : s.selection) {
    allow(i, 1);
    const int m = s.db->portrait_layout.points[i].mirror;
    if (s.doc.toggles.symmetric && m >= 0 && m != i) allow(m, -1);
  }
  return d.cwiseMax(lo).cwiseMin(hi);
}

void move_selection(AppState& s, const Eigen::Vector2d& delta_cm) {
  if (s.selection.empty()) return;
  if (s.drag.start_portrait.size() != s.doc.portrait.size()) s.drag.start_portrait = s.doc.portrait;
  const auto t0 = std::chrono::steady_clock::now();
  if (!s.drag.edited) s.drag.start_pinned = s.doc.pinned;  // this drag's pins are added below
  const Eigen::RowVectorXd next = moved_portrait(s, s.drag.start_portrait, s.selection, delta_cm);
  s.status.propagate_ms = ms_since(t0);
  if (next == s.doc.portrait) return;
  if (!s.drag.edited) {
    s.drag.start_predicted = predicted_points(s);
    push_undo(s);
    s.drag.edited = true;
  }
  s.doc.portrait = next;
  add_pins(s, moved_points(s));
  // What this drag's propagation moved, with what earlier drags' propagation moved and left standing.
  std::vector<int> predicted = propagated_points(s.drag.start_portrait, next, s.doc.pinned);
  predicted.insert(predicted.end(), s.drag.start_predicted.begin(), s.drag.start_predicted.end());
  std::sort(predicted.begin(), predicted.end());
  predicted.erase(std::unique(predicted.begin(), predicted.end()), predicted.end());
  s.doc.predicted.clear();
  for (int i : predicted) s.doc.predicted.emplace_back(i, next.segment<2>(2 * i).transpose());
  requery(s);
}

void add_pins(AppState& s, const std::vector<int>& points) {
  std::vector<int>& p = s.doc.pinned;
  p.insert(p.end(), points.begin(), points.end());
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
}

void reset_to_neutral(AppState& s) {
  if (s.doc.portrait == s.db->neutral_portrait && s.doc.pinned.empty() && s.doc.released.empty()) return;
  push_undo(s);
  s.doc.portrait = s.db->neutral_portrait;
  s.doc.pinned.clear();
  s.doc.predicted.clear();
  s.doc.released.clear();
  requery(s);
  notify(s, "reset to the neutral portrait, every pin released");
}

void release_pins(AppState& s, const std::vector<int>& points) {
  std::vector<int> handles;  // a mouth corner is one handle (poser/handles.h): released as one
  for (int p : points)
    for (int j : handle_of(s.db->portrait_layout, p)) handles.push_back(j);
  std::vector<int> keep;
  for (int p : s.doc.pinned)
    if (std::find(handles.begin(), handles.end(), p) == handles.end()) keep.push_back(p);
  if (keep == s.doc.pinned) return;
  push_undo(s);
  for (int p : s.doc.pinned)
    if (!std::binary_search(keep.begin(), keep.end(), p)) {
      std::erase_if(s.doc.released, [&](const auto& r) { return r.first == p; });
      s.doc.released.emplace_back(p, s.doc.portrait.segment<2>(2 * p).transpose());
    }
  s.doc.pinned = keep;
  requery(s);
}

void release_regions(AppState& s, const std::vector<int>& points) {
  std::vector<int> all;
  for (int p : points) {
    const std::vector<int> r = s.db->portrait_layout.in_region(s.db->portrait_layout.points.at(p).region);
    all.insert(all.end(), r.begin(), r.end());
  }
  release_pins(s, all);
}

void pin_regions(AppState& s, const std::vector<int>& points) {
  const Layout& L = s.db->portrait_layout;
  std::vector<int> add;  // every point of the selected points' regions not yet pinned; a mouth corner as one handle
  for (int p : points)
    for (int r : L.in_region(L.points.at(p).region))
      for (int j : handle_of(L, r))
        if (!std::binary_search(s.doc.pinned.begin(), s.doc.pinned.end(), j)) add.push_back(j);
  std::sort(add.begin(), add.end());
  add.erase(std::unique(add.begin(), add.end()), add.end());
  if (add.empty()) {
    if (points.empty()) return;
    // Pinned already (a library part pins its points) but not held: Pin region holds the face
    // shown, as after a drag (it said "already pinned" and held nothing, which left a library
    // mouth unheld whatever the user clicked).
    if (s.status.valid && s.doc.toggles.hold_pinned && !s.doc.toggles.paper_solver) {
      // Tried on the held list, put back for the undo step's snapshot, then taken.
      std::vector<HeldRegion> held = s.doc.held;
      const std::vector<std::string> would = refresh_holds(s, s.status.match.expression.transpose());
      std::swap(held, s.doc.held);
      if (!would.empty()) {
        push_undo(s);
        s.doc.held = std::move(held);
        requery(s);
        std::string names;
        for (const std::string& r : would) names.append(names.empty() ? "" : ", ").append(r);
        notify(s, "already pinned; now held at the face shown: " + names);
        return;
      }
    }
    notify(s, "every point of the selected regions is already pinned");
    return;
  }
  push_undo(s);
  // Pinned where they are: later drags' propagation holds them and the solver weighs them as placed
  // (a released point pinned again is no longer a release).
  std::erase_if(s.doc.released, [&](const auto& r) { return std::binary_search(add.begin(), add.end(), r.first); });
  add_pins(s, add);
  // A region this finishes is held at the face the user saw when pinning it (Toggles::hold_pinned),
  // this solve included: the pin's own solve (the points now placed) moves the face less.
  if (s.status.valid && !s.doc.toggles.paper_solver)
    refresh_holds(s, s.status.match.expression.transpose());
  requery(s);
  notify(s, std::to_string(add.size()) + (add.size() == 1 ? " point" : " points") +
            " pinned where they are, held by later drags; Release region (or right-click a point) releases them");
}

void place_component(AppState& s, int category, int component) {
  const ComponentLibrary& lib = s.db->library;
  const Eigen::RowVectorXd part =
      lib.place(s.doc.portrait, category, component, s.db->neutral_portrait, s.db->portrait_layout);
  const std::vector<int>& pts = lib.categories.at(category).points;
  push_undo(s);
  for (int i : pts) s.doc.portrait.segment<2>(2 * i) = part.segment<2>(2 * i);
  add_pins(s, pts);
  requery(s);
  // Every point of the part is pinned, so a later drag of one moves that point alone (a kinked
  // lip): say how to reshape the part, as a new user would not guess it.
  std::string name = lib.categories.at(category).name;
  std::replace(name.begin(), name.end(), '_', ' ');
  notify(s, name + " #" + std::to_string(component + 1) +
            " placed and pinned; to reshape it by dragging, box-select it and Release region");
}

void add_face(AppState& s, const FaceSpec& f) {
  push_undo(s);
  s.doc.faces.push_back(f);
  try {
    sync_faces(s);
    requery(s);
  } catch (...) {  // a bad face: take the edit back, then report
    s.doc = s.undo_stack.back();
    s.undo_stack.pop_back();
    sync_faces(s);
    throw;
  }
}

void remove_face(AppState& s, int index) {
  if (index < 0 || index >= static_cast<int>(s.doc.faces.size())) throw InvalidInput("no face " + std::to_string(index));
  push_undo(s);
  s.doc.faces.erase(s.doc.faces.begin() + index);
  sync_faces(s);
  requery(s);
}

void set_toggles(AppState& s, const Toggles& t) {
  if (t == s.doc.toggles) return;
  push_undo(s);
  const bool repose = t.marker_deformer != s.doc.toggles.marker_deformer || t.paper_solver != s.doc.toggles.paper_solver ||
                      t.hold_pinned != s.doc.toggles.hold_pinned;
  s.doc.toggles = t;
  if (repose) requery(s);
}

void replace_points(AppState& s, const Eigen::RowVectorXd& part, const std::vector<int>& points) {
  if (part.size() != s.doc.portrait.size()) throw InvalidInput("replace_points: portrait size mismatch");
  Eigen::RowVectorXd next = s.doc.portrait;
  for (int i : points) next.segment<2>(2 * i) = part.segment<2>(2 * i);
  if (next == s.doc.portrait) return;
  push_undo(s);
  s.doc.portrait = next;
  requery(s);
}

Rect face_viewport(const AppState& s, int i) {
  const int n = std::max<int>(1, s.doc.faces.size());
  const float w = s.faces_rect.w / n;
  return {s.faces_rect.x + i * w, s.faces_rect.y, w, s.faces_rect.h};
}

void frame_all(AppState& s) {
  if (s.poser->faces().empty()) return;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  // The narrow face (ICT vertices 0..6705: brows to chin) sets the height; the width is the
  // whole head's at those heights (the ears too), so narrow viewports (3 faces) crop no head.
  const int n = std::min<int>(std::min(6706, s.kit->face_region_size()), s.kit->num_vertices());
  for (int i = 0; i < static_cast<int>(s.poser->faces().size()); ++i) {
    const Face& f = s.poser->faces()[i];
    if (kit_topology(s, i)) {
      for (int v = 0; v < n; ++v) {
        const Eigen::Vector3f p = f.posed.row(v).transpose().cast<float>();
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      }
    } else if (!f.rig->portrait.empty()) {  // a character: its face is where its portrait points are
      Eigen::Vector3f clo = Eigen::Vector3f::Constant(1e30f), chi = -clo;
      for (const MeshPoint& mp : f.rig->portrait) {
        const Eigen::Vector3f p = mp.on(f.posed).transpose().cast<float>();
        clo = clo.cwiseMin(p), chi = chi.cwiseMax(p);
      }
      const Eigen::Vector3f pad(0, 0.45f * (chi.y() - clo.y()), 0);  // brows to forehead, chin below
      lo = lo.cwiseMin(clo - pad), hi = hi.cwiseMax(chi + pad);
    } else {
      for (int v = 0; v < f.posed.rows(); ++v) {
        const Eigen::Vector3f p = f.posed.row(v).transpose().cast<float>();
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      }
    }
  }
  for (const Face& f : s.poser->faces())
    for (int v = 0; v < f.posed.rows(); ++v) {
      const Eigen::Vector3f p = f.posed.row(v).transpose().cast<float>();
      if (p.y() < lo.y() || p.y() > hi.y()) continue;
      lo.x() = std::min(lo.x(), p.x()), hi.x() = std::max(hi.x(), p.x());
      lo.z() = std::min(lo.z(), p.z()), hi.z() = std::max(hi.z(), p.z());
    }
  const Rect r = face_viewport(s, 0);
  s.camera = frame_box(s.camera, lo, hi, r.h > 0 ? r.w / r.h : 1.0f);
  s.camera_framed = true;
  s.framed_faces = static_cast<int>(s.doc.faces.size());
}

void front_view(AppState& s) {
  s.camera.yaw = 0;
  s.camera.pitch = 0;
  frame_all(s);
}

std::string far_warning_text(double far_distance, bool follows) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "WARNING: far from anything in the database (> %.2f cm)", far_distance);
  return std::string(buf) + (follows ? ": past the captured data, the solve follows the portrait within the kit's bounds"
                                     : ": the blend of the nearest frames cannot follow the portrait here");
}

std::string far_warning(const AppState& s) {
  if (!s.status.valid || !s.status.match.far) return "";
  return far_warning_text(s.db->far_distance,
                          !s.doc.toggles.paper_solver && s.solver->refiner().options().follow_past_data);
}

std::map<std::string, double> arkit_weights(const AppState& s) {
  std::map<std::string, double> out;
  if (!s.status.valid || s.status.match.expression.size() == 0) return out;
  const Eigen::MatrixXd a = arkit_from_ict(s.status.match.expression, s.db->weight_names);
  const auto& names = arkit_names();
  for (size_t k = 0; k < names.size() && static_cast<Eigen::Index>(k) < a.cols(); ++k) {
    std::string n = names[k];
    n[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(n[0])));  // ARKit's own spelling: eyeBlinkLeft
    out[n] = a(0, static_cast<Eigen::Index>(k));
  }
  return out;
}

bool kit_topology(const AppState& s, int face) {
  return face >= 0 && face < static_cast<int>(s.posed_specs.size()) && s.posed_specs[face].character.empty();
}

Eigen::Vector2d face_vertex_on_screen(const AppState& s, int face, int v) {
  if (face < 0 || face >= static_cast<int>(s.poser->faces().size())) return {-1, -1};
  if (v < 0 || v >= s.poser->faces()[face].posed.rows()) return {-1, -1};
  return face_point_on_screen(s, face, s.poser->faces()[face].posed.row(v).transpose());
}

Eigen::Vector2d face_point_on_screen(const AppState& s, int face, const Eigen::Vector3d& p) {
  if (face < 0 || face >= static_cast<int>(s.poser->faces().size())) return {-1, -1};
  const Rect r = face_viewport(s, face);
  const Eigen::Matrix4f M = camera_matrix(s.camera, r.w / std::max(r.h, 1.0f));
  const Eigen::Vector4f c = M * Eigen::Vector4f(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 1.0f);
  const float x = c.x() / c.w(), y = c.y() / c.w();
  return {r.x + (x + 1) / 2 * r.w, r.y + (1 - y) / 2 * r.h};
}

std::vector<std::string> export_all(const AppState& s, const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  // The kit's faces as the studio shows them (no overlay shells over the eyes, its colours), with
  // their own MTL, so Blender and other importers show the eyes.
  const Mesh shown = kit_obj_as_shown(s.kit->neutral(), kKitShownMtl);
  const auto obj_path = [&](size_t i) {
    std::string name = s.poser->faces()[i].name;
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    return dir + "/face" + std::to_string(i) + "-" + name + ".obj";
  };
  // What can be refused (an .mtl mien did not write) is, before any file is written.
  for (size_t i = 0; i < s.poser->faces().size(); ++i) {
    const bool kit = kit_topology(s, static_cast<int>(i));
    if (kit) refuse_foreign_mtl(dir + "/" + kKitShownMtl, obj_path(i));
    check_obj_writable(obj_path(i), kit ? shown : s.poser->faces()[i].mesh());
  }
  // A character in its own file's units and frame, as `mien pose --face` writes it: the OBJ lands
  // where the model it was made from is (a body's head at 1.6 m in metres, not the kit's cm).
  const auto posed_as_written = [&](size_t i) -> Eigen::MatrixXd {
    const Eigen::MatrixXd& V = s.poser->faces()[i].posed;
    if (kit_topology(s, static_cast<int>(i)) || !s.characters || i >= s.posed_specs.size()) return V;
    const auto it = s.characters->loaded.find(s.posed_specs[i].character);
    return it == s.characters->loaded.end() ? V : it->second.to_source(V);
  };
  create_folder(dir);
  bool mtl = false;
  for (size_t i = 0; i < s.poser->faces().size(); ++i) {
    const std::string p = obj_path(i);
    const bool kit = kit_topology(s, static_cast<int>(i));
    // A character: its own mesh, and the .mtl written for its materials when it has none.
    const std::string own_mtl = write_obj(p, kit ? shown : s.poser->faces()[i].mesh(), posed_as_written(i));
    files.push_back(p);
    if (!own_mtl.empty()) files.push_back(own_mtl);
    mtl = mtl || kit;
  }
  if (mtl) {
    write_file_atomic(dir + "/" + kKitShownMtl, kit_mtl_as_shown(shown));
    files.push_back(dir + "/" + kKitShownMtl);  // written too, so counted too
  }
  // The same drawing as `mien draw`: the features plus face 0's outline, jaw and nose lines.
  const Drawing d = s.poser->faces().empty() || !kit_topology(s, 0)
                        ? draw_portrait(s.doc.portrait, s.db->portrait_layout, Eigen::MatrixXd(), Eigen::MatrixXi())
                        : draw_portrait(s.doc.portrait, s.db->portrait_layout, s.poser->faces()[0].posed,
                                        skin_triangles(s.kit->neutral()));
  write_svg(dir + "/portrait.svg", d);
  files.push_back(dir + "/portrait.svg");
  const Eigen::MatrixXd W = s.status.match.expression;
  write_livelink(dir + "/weights.csv", arkit_from_ict(W, s.db->weight_names));
  files.push_back(dir + "/weights.csv");
  return files;
}

std::string error_outcome_text(const AppState& s) {
  return s.error_outcome.empty() ? "Nothing was changed; the studio keeps running." : s.error_outcome;
}

void print_script_error(AppState& s, std::ostream& out) {
  if (s.error.empty()) return;
  out << "mien-studio: " << s.error << "\n";
  s.last_error = std::move(s.error);
  s.error.clear();
}

}  // namespace mien::studio
