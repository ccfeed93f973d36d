#pragma once
// mien-studio's whole UI state in one struct (AppState), and every edit on it as a free
// function. Nothing here touches GL or ImGui, so tests drive it headless.
#include <Eigen/Core>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "photo_panel.h"
#include "mien/database/database.h"
#include "mien/draw/draw.h"
#include "mien/facekit/facekit.h"
#include "mien/poser/poser.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"
#include "timeline.h"

namespace mien::studio {

/// Seconds since an arbitrary start on std::chrono::steady_clock.
double steady_seconds();

/// How long a notice shows in the status line (notify).
enum class NoticeKind {
  Info,      ///< what an action did ("saved …", "undid an edit"): kNoticeSeconds.
  Warning,   ///< something the user should read (a failure, a face left out): kWarningSeconds.
  Progress,  ///< a job under way ("fitting … ..."): until its job replaces it with its outcome.
};
inline constexpr double kNoticeSeconds = 5;
inline constexpr double kWarningSeconds = 12;

/// One face to pose: a name and its identity coefficients (empty = the kit's default face), or
/// a character: the mesh file it was rigged from (its rig in AppState::character_rigs).
struct FaceSpec {
  std::string name;
  std::vector<double> identity;
  std::string character = {};  ///< absolute path of the character's source file ("" = a built-in face).
  bool operator==(const FaceSpec&) const = default;
};

struct CharacterStudio;  // character_panel.h: open/fit jobs, cache, Landmarks mode

/// The switches of the studio; part of the document (undoable, saved in sessions).
struct Toggles {
  bool propagation = true;      ///< moving points drags the rest of the face along (hierarchical PCA).
  /// How far a move propagates: its region (the default, measured best by `mien probes`), its
  /// half of the face, or the whole face (the paper's).
  PropagationScope propagation_scope = PropagationOptions{}.scope;
  /// The scope's moved points predicted from the captured faces nearest on the held points (the
  /// local Gaussian of kLocalFrames frames, PropagationModel::propagate_local), not the
  /// hierarchy's one linear model for every face. On by default: with split_sides in the solver,
  /// region + Similar does as well or better than the hierarchy in every study protocol and in the
  /// probes (docs/ACCURACY.md, the study's tenth round; `mien probes --prop-local 30`).
  bool propagation_similar = true;
  bool symmetric = false;       ///< a move mirrors onto the other side of the face.
  bool show_neighbors = false;  ///< draw the nearest database frames' portraits faintly.
  bool wireframe = false;       ///< overlay the mesh edges on the shaded faces.
  bool show_markers = false;    ///< draw the 90 virtual markers on the faces.
  bool marker_deformer = false; ///< false: blendshapes deformer (default); true: the paper's markers.
  bool paper_solver = false;    ///< false: the refine solver (default, more accurate); true: the paper's K=3 blend.
  bool outline = true;          ///< draw the posed face's silhouette, jaw and nose lines in the portrait.
  /// Edits of other regions hold the face (its depth) of a region whose points are all pinned where
  /// the solve had it when the region was finished (Document::held, RefineSolver's FaceHold at
  /// RefineOptions::hold_weight): a pinned mouth stays as it was posed while a brow is raised (issue 9).
  bool hold_pinned = true;
  bool operator==(const Toggles&) const = default;
};

/// A region the user finished (every point pinned) and the face held for it: while its points stay
/// where they were, pinned or released there (placed_points), every solve holds its face there
/// (Toggles::hold_pinned). Finished by Pin region, it holds the face shown when it was pinned
/// (pin_regions); only Pin region starts a hold. A release does not take the face back, as it does
/// not take the points back; a point of it moved (a drag, a library part, a timeline key) or Reset
/// ends it (every solve drops the holds no longer in force).
struct HeldRegion {
  std::string region;       ///< a portrait layout region (left_brow, upper_lip, …).
  Eigen::RowVectorXd at;    ///< where its points were (x, y for each of Layout::in_region's, in that order), cm.
  Eigen::VectorXd weights;  ///< the solved weights then (the kit's expressions).
  bool operator==(const HeldRegion& o) const {
    return region == o.region && at.size() == o.at.size() && at == o.at && weights.size() == o.weights.size() &&
           weights == o.weights;
  }
};

/// What undo/redo restore and a session file holds.
struct Document {
  Eigen::RowVectorXd portrait;  ///< 1×2P, cm, portrait space (x right, y up).
  std::vector<FaceSpec> faces;
  Toggles toggles;
  /// Points the user has placed (dragged, or set by a library click), ascending: later drags
  /// and propagation hold them, and the solver weighs them as deliberate (RefineSolver).
  std::vector<int> pinned;
  /// The points the user released (right-click, Release region) and where each was then. A
  /// release frees a point for later drags' propagation; it does not take the edit back: while
  /// the point stays there the solver still weighs it as placed (placed_points), so one raised
  /// brow does not become two on a release. Moved, or after Reset, it is an ordinary point.
  /// Undone with the release and kept in the session, so a reopened session poses the same face.
  std::vector<std::pair<int, Eigen::Vector2d>> released;
  /// The points propagation moved on its own (from dragged ones) and where it put them: no
  /// evidence for the solver's local prior (RefineSolver::solve's `predicted`). Each counts only
  /// while it stays there unpinned (predicted_points): Reset, a library part, a photo fit or a
  /// timeline key that moves it, or a drag that places it, ends it. Part of the document so that
  /// undo, redo and a reopened session pose the same face as when it was made.
  std::vector<std::pair<int, Eigen::Vector2d>> predicted;
  Animation animation;  ///< the timeline's keys and frame rate (timeline.h).
  /// The regions finished by Pin region and the face each had then (refresh_holds), dropped by
  /// the solve that finds one no longer in force; part of the document so that undo, redo and a reopened session
  /// hold the face they held when made.
  std::vector<HeldRegion> held;
  bool operator==(const Document& o) const {
    return portrait.size() == o.portrait.size() && portrait == o.portrait && faces == o.faces &&
           toggles == o.toggles && pinned == o.pinned && released == o.released && predicted == o.predicted &&
           animation == o.animation && held == o.held;
  }
};

/// An orbit camera shared by every face view: it looks at `target` from `distance` (cm).
struct Camera {
  Eigen::Vector3f target{0, 0, 0};
  float yaw = 0;       ///< radians about +y; 0 looks at the face from the front (+z).
  float pitch = 0;     ///< radians, positive looks down on the face.
  float distance = 60; ///< cm.
  float fov_y = 0.5236f;  ///< radians (30°).
};

/// Returns the camera's eye position (cm).
Eigen::Vector3f camera_eye(const Camera& c);
/// Returns the 4×4 view-projection matrix for a viewport aspect (width / height).
Eigen::Matrix4f camera_matrix(const Camera& c, float aspect);
/// Returns a camera framing the box [lo, hi] (cm) from the current direction for an aspect.
Camera frame_box(const Camera& c, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float aspect);

/// A screen rectangle (window pixels, y down).
struct Rect {
  float x = 0, y = 0, w = 0, h = 0;
  bool contains(float px, float py) const { return px >= x && py >= y && px < x + w && py < y + h; }
};

/// Where the portrait panel draws the portrait: pixel = origin + scale·(x, −y).
struct PortraitView {
  double scale = 0;               ///< pixels per cm.
  Eigen::Vector2d origin{0, 0};   ///< pixel of the portrait-space origin.
  Rect canvas;                    ///< the drawing area.
  Eigen::Vector2d to_screen(double x, double y) const { return {origin.x() + scale * x, origin.y() - scale * y}; }
  Eigen::Vector2d to_portrait(double px, double py) const {
    return {(px - origin.x()) / scale, -(py - origin.y()) / scale};
  }
};

/// The gesture in progress in the portrait panel.
struct Drag {
  enum Kind { None, MovePoints, BoxSelect } kind = None;
  Eigen::Vector2d start_px{0, 0}, current_px{0, 0};
  Eigen::RowVectorXd start_portrait;  ///< the portrait when the drag began.
  bool edited = false;                ///< an undo step was pushed for this drag.
  bool additive = false;              ///< shift held: box selection adds.
  std::vector<int> start_predicted;   ///< predicted_points when the drag began.
  std::vector<int> start_pinned;      ///< doc.pinned when the drag began (a corner's partner placed before stays).
};

/// The last query: what the search found and how long it took.
struct Status {
  Match match;
  Eigen::RowVectorXd own_portrait;  ///< the posed default face's own portrait (the ghost), 1×2P.
  double own_distance_mm = 0;       ///< mean distance of the user's points to it, mm.
  double propagate_ms = 0;  ///< the last drag step's mirroring + propagation.
  double query_ms = 0;   ///< projection + KD-tree search + blend.
  double update_ms = 0;  ///< query + deforming every face.
  double outline_ms = 0; ///< the last silhouette strokes of the portrait (from face 0's mesh).
  double portrait_ms = 0;  ///< the portrait panel's own CPU work last frame (engine excluded).
  double frame_ms = 0;     ///< the last frame that re-posed or re-rendered the faces: input to swap (set by the main loop).
  double render_ms = 0;    ///< of which rendering: the 3D view, the UI's pixels and the swap.
  bool valid = false;
};

struct AppState {
  AppState() = default;
  AppState(const AppState&) = delete;  // owns a Poser that refers to db and kit
  AppState& operator=(const AppState&) = delete;

  const Database* db = nullptr;
  const FaceKit* kit = nullptr;
  std::unique_ptr<Poser> poser;
  std::unique_ptr<PortraitSolver> solver;  ///< portrait → match (refine or the paper's blend).
  /// db.propagation with the studio's options (one-sided); its scope is set from
  /// doc.toggles.propagation_scope at each use, so the document is the one truth (undo, sessions).
  mutable PropagationModel propagation;
  std::vector<FaceSpec> posed_specs;  ///< the faces the poser holds, in order.
  std::uint64_t poser_generation = 0; ///< bumps when the poser's faces are rebuilt.
  std::uint64_t pose_version = 0;     ///< bumps whenever the posed vertices change.

  Document doc;
  std::vector<int> selection;  ///< selected portrait points, ascending.
  int hovered = -1;            ///< portrait point under the mouse, or -1.
  std::vector<Document> undo_stack, redo_stack;
  Drag drag;
  Camera camera;
  bool camera_framed = false;  ///< the camera has been framed once (done on the first render).
  int framed_faces = 0;        ///< faces side by side when last framed (a new count reframes: other aspect).
  bool request_frame_all = false;
  Status status;

  PortraitView view;
  Rect faces_rect;       ///< the 3D view inside the faces panel (window pixels).
  unsigned faces_texture = 0;  ///< GL texture the renderer draws the faces into (0: none yet).
  /// Screen rectangles of named widgets ("portrait/canvas", "faces/view", "library/mouth/3"…),
  /// recorded by the panels each frame so scripts can aim at them.
  std::map<std::string, Rect> widgets;

  std::string error;           ///< shown in a modal dialog until dismissed.
  std::string error_outcome;   ///< what the error's action did change, said under it; "": nothing (report_error).
  std::string last_error;      ///< the last error, kept once dismissed (or printed in --script mode): the state's "error".
  /// The last notice (notify): shown in the status line until notice_until on `clock`, kept
  /// after that for the state report and tests (as last_error is).
  std::string notice;
  double notice_until = 0;     ///< clock() time the notice stops showing (infinity: while a job runs).
  /// Seconds on a steady clock (the notices' timer); tests replace it with their own.
  std::function<double()> clock = steady_seconds;
  std::string session_path;    ///< Ctrl+S target.
  std::string export_dir;      ///< where Export writes.
  std::string data_dir;        ///< face kit folder's parent (for the OBJ material file).
  int next_seed = 1000;        ///< seed of the next random identity.
  bool quit = false;
  bool animating = false;      ///< something moves on its own (playback): the main loop must not wait for input.
  std::uint64_t edits = 0;     ///< bumps on every undoable edit (push_undo): the timeline reacts to them.
  TimelineUi timeline;         ///< playhead, key selection, clipboard (timeline.h).
  PhotoRef photo;              ///< the reference photo under the portrait (photo_panel.h).
  std::shared_ptr<PhotoJob> photo_job;  ///< a photo being opened on a worker thread, or null.
  std::string dialog;          ///< a dialog to open next frame: "open", "save_as", "export" (UI only).
  std::string path_input;      ///< the path typed into that dialog.
  std::vector<double> update_log_ms;  ///< update_ms of every requery (for --report-timing).
  /// Characters loaded or fitted (by source path): faces whose spec names one are posed from it.
  std::map<std::string, std::shared_ptr<const FaceRig>> character_rigs;
  std::shared_ptr<CharacterStudio> characters;  ///< fit jobs and their UI (character_panel.h).
  std::string character_cache_dir;              ///< where fitted rigs are cached ("" = none).
  /// Pixels: while the portrait moves (points dragged, the timeline playing or scrubbed) its lines
  /// are drawn through simplified_line's points at this tolerance; whole at rest. 0: always whole.
  float moving_stroke_tolerance = 0;
  std::vector<Stroke> outline;        ///< silhouette strokes of face 0 for the portrait panel.
  std::uint64_t outline_version = ~0ull;  ///< pose_version the outline was made for.
};

/// Maximum undo steps kept.
inline constexpr size_t kUndoLimit = 500;

/// Sets up a state on a database and kit (both must outlive it): the neutral portrait, one
/// default face, the query done. Propagation uses db.propagation (nothing when it is empty).
void init_state(AppState& s, const Database& db, const FaceKit& kit);

/// Returns the preset identities offered in the faces panel: "Default" then a few fixed seeds.
std::vector<FaceSpec> identity_presets(const FaceKit& kit);
/// Returns a face with a random identity (seed s.next_seed, then increments it).
FaceSpec random_face(AppState& s);

/// Records the current document as an undo step (call before changing it); clears redo.
void push_undo(AppState& s);
/// Restores the previous / next document; returns false when there is none.
bool undo(AppState& s);
bool redo(AppState& s);
/// Replaces the document (faces rebuilt if they differ, query redone). Not an undo step.
void set_document(AppState& s, const Document& d);

/// Rebuilds the poser's faces if they differ from doc.faces.
void sync_faces(AppState& s);
/// Runs the search on doc.portrait and poses every face; fills status, bumps pose_version.
void requery(AppState& s);
/// The points of s.doc.predicted still where propagation put them and not placed, ascending: what
/// requery passes the solver as `predicted`.
std::vector<int> predicted_points(const AppState& s);
/// The user's placements, ascending: the pinned points and the released ones still where they
/// were released (Document::released). What requery passes the solver as `placed`.
std::vector<int> placed_points(const AppState& s);

/// The holds in force: the regions of s.doc.held whose points are all placed (placed_points) and
/// where they were held, each point holding its region's weights (empty with Toggles::hold_pinned off or the
/// paper's solver). What requery passes the solver as `hold`.
FaceHold face_hold(const AppState& s);
/// Drops the regions of s.doc.held no longer in force and adds every region whose points are all
/// pinned and not held, at weights `w` (pin_regions passes the face shown). Returns the regions it added.
std::vector<std::string> refresh_holds(AppState& s, const Eigen::VectorXd& w);

/// Returns the portrait point nearest to a screen position within radius_px, or -1.
int pick_point(const AppState& s, double px, double py, double radius_px = 9);
/// Returns the points whose screen positions lie inside the rectangle spanned by a and b.
std::vector<int> points_in_box(const AppState& s, const Eigen::Vector2d& a, const Eigen::Vector2d& b);
/// Returns the screen position (window pixels) of portrait point i of the current portrait.
Eigen::Vector2d point_on_screen(const AppState& s, int i);

/// The points a move of the selection actually moves: the selection, plus the mirror
/// partners when symmetric editing is on (ascending).
std::vector<int> moved_points(const AppState& s);
/// Moves the selection by `delta` (cm, portrait space) from drag.start_portrait, mirroring
/// (symmetric) and propagating (propagation) as toggled, then requeries. Pushes one undo step
/// per drag.
void move_selection(AppState& s, const Eigen::Vector2d& delta_cm);
/// A drag's pixel offset `d` from where it began, cut so every moved point (the selection and,
/// with Symmetric on, its mirrors, from s.drag.start_portrait) stays on the paper, `margin_px`
/// inside s.view.canvas: a point dragged past the panel's edge stops there, visible and within
/// reach, instead of landing off the paper where it could only be undone.
Eigen::Vector2d drag_on_paper(const AppState& s, const Eigen::Vector2d& d, double margin_px = 6);
/// Returns the portrait after moving `points` by delta from `from`, with mirror partners
/// moved by (−dx, dy) when symmetric (midline points move vertically only), propagated when on.
Eigen::RowVectorXd moved_portrait(const AppState& s, const Eigen::RowVectorXd& from,
                                  const std::vector<int>& points, const Eigen::Vector2d& delta_cm);

/// Edits, each one undoable.
/// Reset: the neutral portrait, every pin released.
void reset_to_neutral(AppState& s);
/// Releases pins: the given points (right-click), or every point of their regions.
void release_pins(AppState& s, const std::vector<int>& points);
/// Pins points (not an undo step of its own: part of the edit that placed them).
void add_pins(AppState& s, const std::vector<int>& points);
void release_regions(AppState& s, const std::vector<int>& points);
/// "Pin region": pins every point of the selected points' regions where it is now (a mouth
/// corner's handle as one), one undo step, so later drags' propagation holds a finished region
/// (docs/ACCURACY.md, the study's seventeenth round). No step when all are pinned already.
void pin_regions(AppState& s, const std::vector<int>& points);
/// A library click: component j of category c placed by its anchors (ComponentLibrary::place)
/// and its points pinned.
void place_component(AppState& s, int category, int component);
void add_face(AppState& s, const FaceSpec& f);
void remove_face(AppState& s, int index);
void set_toggles(AppState& s, const Toggles& t);
/// Replaces the points of `points` by those of `part` (1×2P; other entries ignored).
void replace_points(AppState& s, const Eigen::RowVectorXd& part, const std::vector<int>& points);

/// Returns the frontal-view screen positions of face 0's vertex `v` in the faces view, using
/// the same camera as the renderer (window pixels), or (-1,-1) when there is no face.
Eigen::Vector2d face_vertex_on_screen(const AppState& s, int face, int v);
/// Returns the screen position (window pixels) of a point p (cm) in face `face`'s viewport.
Eigen::Vector2d face_point_on_screen(const AppState& s, int face, const Eigen::Vector3d& p);
/// True when face i has the kit's topology (a built-in face, not a character).
bool kit_topology(const AppState& s, int face);
/// Returns the viewport rectangle of face i inside faces_rect (side by side).
Rect face_viewport(const AppState& s, int i);
/// Frames the camera on every face's head (the same camera serves all viewports).
void frame_all(AppState& s);
/// The front view: yaw and pitch back to 0, then framed.
void front_view(AppState& s);

/// Says `text` in the status line for as long as its kind lasts (NoticeKind), from now on s.clock.
/// The same text said again shows for its full time again.
void notify(AppState& s, std::string text, NoticeKind kind = NoticeKind::Info);
/// The notice when it is still showing, else "" (the status line's second part).
std::string shown_notice(const AppState& s);

/// The status line's far-from-data warning ("" when the query is near the data): says that the
/// refine solve follows the portrait past the data (or that the paper's blend does not).
std::string far_warning(const AppState& s);
/// That warning's text for a far threshold (cm), for a solve that follows the portrait or not.
std::string far_warning_text(double far_distance, bool follows);
/// The solved weights of the default face as ARKit blendshapes, by ARKit's camelCase names
/// (eyeBlinkLeft, mouthSmileLeft, …) → value in [0,1]; empty before the first query.
std::map<std::string, double> arkit_weights(const AppState& s);

/// Writes every posed face (OBJ, with the kit's material file), the portrait (SVG) and the
/// blended weights (Live Link Face CSV, one frame) into `dir` (created). Returns the files.
std::vector<std::string> export_all(const AppState& s, const std::string& dir);

/// --script mode: an error goes to `out` ("mien-studio: ...") at once instead of waiting in the
/// dialog, and is kept as s.last_error (the dialog's text and the state report's "error").
void print_script_error(AppState& s, std::ostream& out);

/// Shows `what` in the error dialog. `outcome` says what the action did change anyway (a session
/// opened without one of its faces); "" when it changed nothing, which the dialog then says.
inline void report_error(AppState& s, std::string what, std::string outcome = {}) {
  s.error = std::move(what);
  s.error_outcome = std::move(outcome);
}

/// The line under the error in its dialog (and the state report's "error_outcome").
std::string error_outcome_text(const AppState& s);

/// Runs `f`; a thrown exception becomes s.error (shown in a dialog) instead of ending the app.
/// Every edit that throws is taken back, so such an error changed nothing.
template <class F>
void guarded(AppState& s, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    report_error(s, e.what());
  }
}

}  // namespace mien::studio
