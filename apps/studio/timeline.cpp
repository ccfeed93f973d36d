#include "timeline.h"

#include "character_panel.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "app_state.h"
#include "mien/anim/export.h"
#include "mien/character/rig.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"
#include "mien/io/path.h"
#include "mien/refine/refine.h"

namespace mien::studio {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kMinView = 4.0;  // seconds the track always shows

double frame_time(int f, double fps) { return f / fps; }
double snap(double t, double fps) { return frame_time(static_cast<int>(std::lround(std::max(0.0, t) * fps)), fps); }
// Half a frame: keys closer than this share a frame.
double same_frame(double fps) { return 0.5 / fps; }

// Keys edits are undo steps of the document; they must not count as the "edits elsewhere"
// that auto-key and stop-on-edit react to.
void push_key_undo(AppState& s) {
  push_undo(s);
  s.timeline.seen_edits = s.edits;
}

void clamp_selection(AppState& s) {
  auto& sel = s.timeline.selected;
  const int n = static_cast<int>(s.doc.animation.keys.size());
  sel.erase(std::remove_if(sel.begin(), sel.end(), [&](int i) { return i < 0 || i >= n; }), sel.end());
  std::sort(sel.begin(), sel.end());
  sel.erase(std::unique(sel.begin(), sel.end()), sel.end());
}

Key current_key(const AppState& s, double t) {
  Key k;
  k.time = t;
  k.weights = s.status.match.expression.transpose();
  k.portrait = s.doc.portrait;
  k.pins = s.doc.pinned;
  return k;
}

// The key at t (same frame), or -1.
int key_on_frame(const Animation& a, double t) { return key_at(a.keys, t, same_frame(a.fps) * 0.999); }

}  // namespace

int frame_of(double t, double fps) { return static_cast<int>(std::floor(std::max(0.0, t) * fps + 1e-6)); }

double view_end(const AppState& s) {
  const auto& k = s.doc.animation.keys;
  return std::max(kMinView, k.empty() ? 0.0 : std::ceil(k.back().time + 0.5));
}

double playback_end(const AppState& s) {
  const auto& k = s.doc.animation.keys;
  return !k.empty() && k.back().time > 0 ? k.back().time : view_end(s);
}

int set_key(AppState& s) {
  Animation& a = s.doc.animation;
  const double t = snap(s.timeline.playhead, a.fps);
  Key k = current_key(s, t);
  const int at = key_on_frame(a, t);
  if (at >= 0) {
    k.interp = a.keys[at].interp;
    if (a.keys[at] == k) {  // already keyed: nothing to undo
      s.timeline.selected = {at};
      return at;
    }
  }
  push_key_undo(s);
  if (at >= 0) a.keys.erase(a.keys.begin() + at);
  const int i = insert_key(a.keys, std::move(k));
  s.timeline.selected = {i};
  s.timeline.playhead = t;
  s.timeline.shown_frame = frame_of(t, a.fps);
  return i;
}

void delete_keys(AppState& s, const std::vector<int>& keys) {
  std::vector<int> del;
  for (int i : keys)
    if (i >= 0 && i < static_cast<int>(s.doc.animation.keys.size())) del.push_back(i);
  std::sort(del.begin(), del.end());
  del.erase(std::unique(del.begin(), del.end()), del.end());
  if (del.empty()) return;
  push_key_undo(s);
  for (auto it = del.rbegin(); it != del.rend(); ++it) s.doc.animation.keys.erase(s.doc.animation.keys.begin() + *it);
  s.timeline.selected.clear();
  show_frame(s, true);
  notify(s, "deleted " + std::to_string(del.size()) + (del.size() == 1 ? " key" : " keys"));
}

std::vector<Key> moved_keys(const std::vector<Key>& keys, const std::vector<int>& moved, double dt, double fps,
                            std::vector<int>* moved_out) {
  std::vector<char> is_moved(keys.size(), 0);
  for (int i : moved)
    if (i >= 0 && i < static_cast<int>(keys.size())) is_moved[i] = 1;
  dt = std::lround(dt * fps) / fps;  // whole frames: keys on frames stay on frames
  double lo = 1e300;                 // the earliest moved key stops at 0, the others keep their spacing
  for (size_t i = 0; i < keys.size(); ++i)
    if (is_moved[i]) lo = std::min(lo, keys[i].time);
  if (lo < 1e300) dt = std::max(dt, -lo);
  std::vector<Key> out;
  std::vector<double> times;
  for (size_t i = 0; i < keys.size(); ++i)
    if (!is_moved[i]) out.push_back(keys[i]);
  for (size_t i = 0; i < keys.size(); ++i) {
    if (!is_moved[i]) continue;
    Key k = keys[i];
    k.time = std::max(0.0, k.time + dt);
    times.push_back(k.time);
    insert_key(out, std::move(k), same_frame(fps) * 0.999);  // landing on an unmoved key replaces it
  }
  if (moved_out) {
    moved_out->clear();
    for (double t : times)
      if (const int i = key_at(out, t, same_frame(fps) * 0.999); i >= 0) moved_out->push_back(i);
    std::sort(moved_out->begin(), moved_out->end());
    moved_out->erase(std::unique(moved_out->begin(), moved_out->end()), moved_out->end());
  }
  return out;
}

void drag_selected_keys(AppState& s, double dt) {
  TimelineUi& ui = s.timeline;
  std::vector<int> sel;
  std::vector<Key> next = moved_keys(ui.drag_keys, ui.drag_selected, dt, s.doc.animation.fps, &sel);
  if (next == s.doc.animation.keys) return;
  if (!ui.drag_edited) {
    push_key_undo(s);
    ui.drag_edited = true;
  }
  s.doc.animation.keys = std::move(next);
  ui.selected = sel;
}

void move_selected_keys(AppState& s, double dt) {
  clamp_selection(s);
  if (s.timeline.selected.empty()) return;
  std::vector<int> sel;
  std::vector<Key> next = moved_keys(s.doc.animation.keys, s.timeline.selected, dt, s.doc.animation.fps, &sel);
  if (next == s.doc.animation.keys) return;
  push_key_undo(s);
  s.doc.animation.keys = std::move(next);
  s.timeline.selected = sel;
  show_frame(s, true);
}

int copy_keys(AppState& s) {
  clamp_selection(s);
  auto& clip = s.timeline.clipboard;
  clip.clear();
  for (int i : s.timeline.selected) clip.push_back(s.doc.animation.keys[i]);
  if (!clip.empty()) {
    const double t0 = clip.front().time;
    for (Key& k : clip) k.time -= t0;
  }
  return static_cast<int>(clip.size());
}

int paste_keys(AppState& s) {
  const auto& clip = s.timeline.clipboard;
  if (clip.empty()) return 0;
  Animation& a = s.doc.animation;
  const double t0 = snap(s.timeline.playhead, a.fps);
  push_key_undo(s);
  std::vector<double> times;
  int replaced = 0;  // keys already on those frames: said, as a paste over them is easy to miss
  for (Key k : clip) {
    k.time = t0 + k.time;
    times.push_back(k.time);
    const size_t before = a.keys.size();
    insert_key(a.keys, std::move(k), same_frame(a.fps) * 0.999);
    replaced += a.keys.size() == before;
  }
  char at[32];
  std::snprintf(at, sizeof at, "%.2f s", t0);
  notify(s, "pasted " + std::to_string(clip.size()) + (clip.size() == 1 ? " key" : " keys") + " at " + at +
            (replaced ? ", replacing " + std::to_string(replaced) : ""));
  s.timeline.selected.clear();
  for (double t : times)
    if (const int i = key_at(a.keys, t, 1e-12); i >= 0) s.timeline.selected.push_back(i);
  clamp_selection(s);
  show_frame(s, true);
  return static_cast<int>(clip.size());
}

void set_interp(AppState& s, const std::vector<int>& keys, Interp mode) {
  Animation& a = s.doc.animation;
  bool change = false;
  for (int i : keys)
    if (i >= 0 && i < static_cast<int>(a.keys.size()) && a.keys[i].interp != mode) change = true;
  if (!change) return;
  push_key_undo(s);
  for (int i : keys)
    if (i >= 0 && i < static_cast<int>(a.keys.size())) a.keys[i].interp = mode;
  show_frame(s, true);
}

void set_fps(AppState& s, double fps) {
  if (std::find(std::begin(kTimelineRates), std::end(kTimelineRates), fps) == std::end(kTimelineRates))
    throw InvalidInput("frame rate " + std::to_string(fps) + " is not one of 24, 30, 60");
  if (fps == s.doc.animation.fps) return;
  push_key_undo(s);
  s.doc.animation.fps = fps;
  s.timeline.playhead = snap(s.timeline.playhead, fps);
  show_frame(s, true);
}

bool timeline_moving(const AppState& s) {
  return s.timeline.playing || s.timeline.scrubbing || s.timeline.dragging_keys;
}

Eigen::VectorXd timeline_weights(const AppState& s, double t) { return evaluate(s.doc.animation.keys, t); }

void seek(AppState& s, double t) {
  s.timeline.playhead = snap(t, s.doc.animation.fps);
  show_frame(s);
}

void show_frame(AppState& s, bool force) {
  TimelineUi& ui = s.timeline;
  const Animation& a = s.doc.animation;
  if (a.keys.empty()) {
    ui.shown_frame = -1;
    return;
  }
  const int f = frame_of(ui.playhead, a.fps);
  if (!force && f == ui.shown_frame) return;
  ui.shown_frame = f;
  const auto t0 = std::chrono::steady_clock::now();
  const double t = frame_time(f, a.fps);
  const int k = key_on_frame(a, t);
  const int P = s.db->num_points();
  Eigen::VectorXd w;
  if (k >= 0 && !ui.playing && a.keys[k].portrait.size() == 2 * P) {
    // Resting on a key: exactly what was keyed, to edit on from there.
    w = a.keys[k].weights;
    s.doc.portrait = a.keys[k].portrait;
    s.doc.pinned = a.keys[k].pins;
  } else {
    w = evaluate(a.keys, t);
    s.doc.portrait = s.solver->refiner().portrait_of_weights(w);  // the posed face's own portrait
    // Pins hold from the key before (they mark what was placed there).
    const auto it = std::upper_bound(a.keys.begin(), a.keys.end(), t + 1e-9, [](double x, const Key& key) { return x < key.time; });
    s.doc.pinned = it == a.keys.begin() ? a.keys.front().pins : std::prev(it)->pins;
  }
  if (w.size() != s.kit->num_expressions()) return;  // keys of another kit: shown as the portrait only
  // The frames, distance and far flag from the search (cheap); the pose from the timeline.
  Match m = match_portrait(*s.db, s.doc.portrait, 3);
  m.expression = w.transpose();
  m.markers = s.kit->pose_vertices(m.expression, s.db->marker_layout.vertices());
  s.status.match = std::move(m);
  s.status.own_portrait = s.solver->refiner().portrait_of_weights(w);
  s.status.own_distance_mm = 0;
  for (int i = 0; i < P; ++i)
    s.status.own_distance_mm += (s.status.own_portrait.segment<2>(2 * i) - s.doc.portrait.segment<2>(2 * i)).norm();
  s.status.own_distance_mm *= 10.0 / std::max(1, P);
  s.poser->pose(s.status.match, s.doc.toggles.marker_deformer ? DeformerKind::Markers : DeformerKind::Blendshapes);
  s.status.valid = true;
  ++s.pose_version;
  ui.show_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void toggle_playback(AppState& s) {
  TimelineUi& ui = s.timeline;
  ui.playing = !ui.playing;
  if (ui.playing && ui.playhead >= playback_end(s) - 1e-9) ui.playhead = 0;
  // The frame in hand shows first; the next tick moves on (and does not count the idle time
  // before the start, which can be a quarter of a second).
  ui.just_started = ui.playing;
  if (!ui.playing) ui.playhead = snap(ui.playhead, s.doc.animation.fps);
  show_frame(s, true);
  if (ui.playing) ++ui.frames_due, ++ui.frames_shown;
}

void tick_playback(AppState& s, double dt) {
  TimelineUi& ui = s.timeline;
  if (!ui.playing) return;
  if (ui.just_started) {
    ui.just_started = false;
    return;
  }
  const double fps = s.doc.animation.fps, end = playback_end(s);
  const int from = frame_of(ui.playhead, fps);
  double t = ui.fixed_step ? frame_time(from + 1, fps) : ui.playhead + std::max(0.0, dt);
  // The frames whose time came: counted on the unwrapped time (a loop is a whole number of
  // frames, so the fmod below keeps the phase), up to the end without looping.
  int due = frame_of(std::min(t, ui.loop ? t : end), fps) - from;
  if (t > end + 1e-9) {
    if (ui.loop) {
      t = ui.fixed_step ? 0.0 : std::fmod(t, end + 1.0 / fps);  // the last frame shows for a frame, then 0
      if (frame_of(t, fps) > frame_of(end, fps)) t = 0;  // a hair under a whole loop: the next loop's frame 0
    } else {
      t = end;
      ui.playing = false;
    }
  }
  ui.playhead = t;
  if (due > 0) ui.frames_due += due, ++ui.frames_shown;
  show_frame(s, !ui.playing);
}

double playback_wait(const AppState& s, double since_tick) {
  const TimelineUi& ui = s.timeline;
  if (!ui.playing || ui.just_started || ui.fixed_step) return 0;
  const double fps = s.doc.animation.fps;
  const double next = frame_time(frame_of(ui.playhead, fps) + 1, fps);  // the next frame's time, unwrapped
  return std::max(0.0, next - ui.playhead - std::max(0.0, since_tick));
}

void timeline_after_edits(AppState& s) {
  TimelineUi& ui = s.timeline;
  clamp_selection(s);
  if (s.edits == ui.seen_edits) return;
  if (s.drag.kind != Drag::None) return;  // a drag in progress: key it once, on release
  ui.seen_edits = s.edits;
  ui.playing = false;
  ui.playhead = snap(ui.playhead, s.doc.animation.fps);
  if (!ui.auto_key || s.undo_stack.empty()) return;
  // The edit's state before is the top of the undo stack: key a change of the pose only (not a
  // view toggle, nor an edit that replaced the animation, such as opening a session).
  const Document& before = s.undo_stack.back();
  const bool pose_changed = !(before.portrait.size() == s.doc.portrait.size() && before.portrait == s.doc.portrait) ||
                            before.pinned != s.doc.pinned;
  if (!pose_changed || !(before.animation == s.doc.animation)) return;
  Animation& a = s.doc.animation;
  const double t = snap(ui.playhead, a.fps);
  Key k = current_key(s, t);
  if (const int at = key_on_frame(a, t); at >= 0) {
    k.interp = a.keys[at].interp;
    a.keys.erase(a.keys.begin() + at);
  }
  ui.selected = {insert_key(a.keys, std::move(k))};  // in the edit's own undo step
  ui.shown_frame = frame_of(t, a.fps);
}

// ---- export ----------------------------------------------------------------------------------

namespace {

std::vector<Key> arkit_keys(const AppState& s) {
  std::vector<Key> out;
  for (const Key& k : s.doc.animation.keys) {
    if (k.weights.size() != static_cast<Eigen::Index>(s.db->weight_names.size()))
      throw InvalidInput("key at t=" + std::to_string(k.time) + " has " + std::to_string(k.weights.size()) +
                         " weights, the database's kit " + std::to_string(s.db->weight_names.size()));
    Key a;
    a.time = k.time;
    a.interp = k.interp;
    a.weights = arkit_from_ict(k.weights.transpose(), s.db->weight_names).row(0).transpose();
    out.push_back(std::move(a));
  }
  return out;
}

// OUT for the first face; after it OUT's stem + "_" + the character's name (its file's stem, so
// the user finds it), or + "_face<i>" for a built-in face or a name already taken.
std::string face_file(const std::string& out, int face, bool first, const std::string& character,
                      const std::vector<std::string>& taken) {
  if (first) return out;
  const fs::path p(out);
  const auto named = [&](const std::string& tail) {
    return (p.parent_path() / (p.stem().string() + "_" + tail + p.extension().string())).string();
  };
  if (!character.empty()) {
    const std::string f = named(character_mesh_name(character));
    if (std::find(taken.begin(), taken.end(), f) == taken.end()) return f;
  }
  return named("face" + std::to_string(face));
}

// The faces asked for that exist, sorted, each once: what the export writes and its dialog lists.
std::vector<int> chosen_faces(const AppState& s, const std::vector<int>& faces) {
  std::vector<int> chosen;
  for (int f : faces)
    if (f >= 0 && f < static_cast<int>(s.doc.faces.size())) chosen.push_back(f);
  std::sort(chosen.begin(), chosen.end());
  chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
  return chosen;
}

}  // namespace

std::vector<std::string> animation_files(const AppState& s, const std::string& out, const std::vector<int>& faces) {
  if (has_extension(out, ".csv")) return {out};
  const std::vector<int> chosen = chosen_faces(s, faces);
  std::vector<std::string> files;
  for (size_t i = 0; i < chosen.size(); ++i)
    files.push_back(face_file(out, chosen[i], i == 0, s.doc.faces[chosen[i]].character, files));
  return files;
}

std::vector<std::string> export_animation(const AppState& s, const std::string& out, const std::vector<int>& faces) {
  if (s.doc.animation.keys.empty()) throw InvalidInput("export animation: there are no keys (set one with K)");
  if (!has_extension(out, ".glb") && !has_extension(out, ".csv")) throw InvalidInput(out + ": the animation file must end in .glb or .csv");
  const std::vector<Key> keys = arkit_keys(s);
  check_keys(keys, 0.0, 1.0);
  const double fps = s.doc.animation.fps;
  // As mien animate: one key is a pose (no animation), more are sampled at fps.
  const Eigen::VectorXd times = keys.size() == 1 ? Eigen::VectorXd::Zero(1) : sample_times(keys, fps);
  const Eigen::MatrixXd W = keys.size() == 1 ? Eigen::MatrixXd(keys[0].weights.transpose()) : sample(keys, fps);
  create_folder(fs::path(out).parent_path().string());
  if (has_extension(out, ".csv")) {
    write_livelink(out, W, fps);
    return {out};
  }
  const std::vector<int> chosen = chosen_faces(s, faces);
  if (chosen.empty()) throw InvalidInput(out + ": choose at least one face to export");
  // A character is its rig file's mesh and ARKit morph targets (what mien animate --face reads);
  // the built-in faces are made from the kit.
  std::vector<GltfMesh> meshes(chosen.size());
  std::vector<Eigen::VectorXd> ids;
  std::vector<std::string> names;
  std::vector<size_t> kit_slots;
  for (size_t i = 0; i < chosen.size(); ++i) {
    const FaceSpec& f = s.doc.faces[chosen[i]];
    if (!f.character.empty()) {
      meshes[i] = read_gltf(character_rig_file(s, f.character));
      place_in_source_frame(meshes[i], character_rig_file(s, f.character));  // where the user's file had the head, as mien animate --face
      meshes[i].name = character_mesh_name(f.character);  // a rig cached before rigs were named says "character"
      continue;
    }
    const auto& id = f.identity;
    ids.push_back(Eigen::Map<const Eigen::VectorXd>(id.data(), static_cast<Eigen::Index>(id.size())));
    names.push_back(f.name);
    kit_slots.push_back(i);
  }
  if (!ids.empty()) {
    std::vector<GltfMesh> kit_meshes = kit_faces_gltf(*s.kit, ids, names);
    for (size_t j = 0; j < kit_slots.size(); ++j) meshes[kit_slots[j]] = std::move(kit_meshes[j]);
  }
  const std::vector<std::string> files = animation_files(s, out, chosen);  // what the dialog said
  std::vector<std::string> bytes;  // every file is made before any is written
  for (size_t i = 0; i < meshes.size(); ++i) {
    if (set_arkit_weights(meshes[i], times, W) == 0)
      throw InvalidInput(out + ": face '" + s.doc.faces[chosen[i]].name + "' has no morph target with an ARKit name");
    bytes.push_back(gltf_binary(meshes[i], kFaceGltfOptions));
  }
  for (size_t i = 0; i < files.size(); ++i) write_file_atomic(files[i], bytes[i]);
  return files;
}

json keys_json_for_cli(const AppState& s) {
  json keys = json::array();
  for (const Key& k : arkit_keys(s)) {
    json w = json::object();
    for (Eigen::Index a = 0; a < k.weights.size(); ++a)
      if (k.weights(a) != 0) w[arkit_camel_names()[a]] = k.weights(a);
    keys.push_back({{"time", k.time}, {"weights", w}, {"interp", interp_name(k.interp)}});
  }
  return {{"keys", keys}};
}

// ---- sessions and state ----------------------------------------------------------------------

json animation_json(const Animation& a) {
  json keys = json::array();
  for (const Key& k : a.keys) {
    json kj = {{"time", k.time},
               {"interp", interp_name(k.interp)},
               {"weights", std::vector<double>(k.weights.data(), k.weights.data() + k.weights.size())}};
    if (k.portrait.size()) kj["portrait"] = std::vector<double>(k.portrait.data(), k.portrait.data() + k.portrait.size());
    if (!k.pins.empty()) kj["pins"] = k.pins;
    keys.push_back(std::move(kj));
  }
  return {{"fps", a.fps}, {"keys", keys}};
}

json timeline_state_json(const AppState& s) {
  const TimelineUi& ui = s.timeline;
  const Animation& a = s.doc.animation;
  json j = {{"playhead", ui.playhead},
            {"frame", frame_of(ui.playhead, a.fps)},
            {"fps", a.fps},
            {"playing", ui.playing},
            {"auto_key", ui.auto_key},
            {"loop", ui.loop},
            {"selected_keys", ui.selected},
            {"clipboard", ui.clipboard.size()},
            {"key_times", json::array()},
            {"view_end", view_end(s)},
            {"playback_end", playback_end(s)}};
  for (const Key& k : a.keys) j["key_times"].push_back(k.time);
  const Eigen::RowVectorXd& w = s.status.match.expression;
  j["weights"] = std::vector<double>(w.data(), w.data() + w.size());
  j["weight_names"] = s.db->weight_names;
  if (!a.keys.empty()) {
    try {
      j["cli_keys"] = keys_json_for_cli(s);
    } catch (const InvalidInput&) {  // keys of another kit: nothing the CLI could take
    }
  }
  return j;
}

}  // namespace mien::studio
