#pragma once
// The studio's timeline: keys of the pose (portrait, pins, the kit's weights) at times, played
// at 24/30/60 fps and interpolated per key by src/mien/anim; copy/paste, auto-key, and the
// export of the animation (glTF, Live Link Face CSV) with the writers `mien animate` uses.
//
// The keys and the frame rate are part of the document (undo/redo restore them, sessions save
// them); the playhead, the key selection and the clipboard are UI state. Every key edit below
// is one undo step on the studio's own stack (push_undo).
#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mien/anim/anim.h"

namespace mien::studio {

struct AppState;

/// The frame rates the timeline offers.
inline constexpr double kTimelineRates[] = {24, 30, 60};

/// The animation of a document.
struct Animation {
  std::vector<Key> keys;  ///< in time order; weights: the kit's expressions (the solver's E).
  double fps = 30;        ///< one of kTimelineRates.
  bool operator==(const Animation& o) const { return keys == o.keys && fps == o.fps; }
};

/// The timeline's UI state (neither undone nor saved).
struct TimelineUi {
  double playhead = 0;          ///< seconds; a frame time except while playing.
  bool playing = false;
  bool loop = true;
  bool auto_key = false;        ///< every pose edit keys itself at the playhead.
  bool fixed_step = false;      ///< playback advances one frame per rendered frame (scripts: reproducible).
  bool just_started = false;    ///< the first frame of playback shows the playhead's frame itself.
  std::vector<int> selected;    ///< selected keys (indices, ascending).
  std::vector<Key> clipboard;   ///< copied keys, times relative to the first.
  std::uint64_t seen_edits = 0; ///< AppState::edits already looked at (auto-key, stop on edit).
  int shown_frame = -1;         ///< the frame whose pose was last applied (-1: none).
  double show_ms = 0;           ///< the last show_frame's work: search, weights, portrait, posing every face.
  // Playback's frames since the studio started (--report-timing): every animation frame whose
  // time came while playing (due), and those a tick showed (shown); due - shown were dropped.
  long frames_due = 0, frames_shown = 0;
  // A drag of keys in the track.
  bool dragging_keys = false, drag_edited = false, scrubbing = false;
  float drag_start_x = 0;
  std::vector<Key> drag_keys;   ///< the keys when the drag began.
  std::vector<int> drag_selected;
  // File → Export animation…
  bool export_open = false;
  std::string export_path;
  std::vector<char> export_faces;  ///< per face: chosen.
};

// ---- the model (no ImGui) ----------------------------------------------------------------

/// Returns the frame index of time t at fps (the frame at or before it).
int frame_of(double t, double fps);
/// Returns the end of playback: the last key's time (when later than 0), else the view's end.
double playback_end(const AppState& s);
/// Returns the shown range of the track, [0, view_end]: at least 4 s, and half a second past
/// the last key rounded up to whole seconds.
double view_end(const AppState& s);

/// Stores the current pose (portrait, pins, weights) as a key at the playhead's frame
/// (replacing a key there, keeping its interpolation); selects it. One undo step.
int set_key(AppState& s);
/// Deletes keys (indices). One undo step; nothing when the list is empty.
void delete_keys(AppState& s, const std::vector<int>& keys);
/// Returns `keys` with the keys `moved` shifted by dt seconds (snapped to frames of fps, never
/// before 0), sorted by time; a moved key landing on an unmoved one replaces it. `moved_out`
/// receives the moved keys' new indices.
std::vector<Key> moved_keys(const std::vector<Key>& keys, const std::vector<int>& moved, double dt, double fps,
                            std::vector<int>* moved_out = nullptr);
/// Moves the selected keys by dt from the keys at the start of a drag (TimelineUi::drag_keys);
/// one undo step per drag (the first move pushes it).
void drag_selected_keys(AppState& s, double dt);
/// Moves the selected keys by dt now (one undo step).
void move_selected_keys(AppState& s, double dt);
/// Copies the selected keys to the clipboard; returns how many.
int copy_keys(AppState& s);
/// Pastes the clipboard at the playhead (the first copied key at the playhead's frame),
/// replacing keys at the same times; selects the pasted keys. One undo step. Returns how many.
int paste_keys(AppState& s);
/// Sets the interpolation of keys (the segment after each). One undo step when it changes.
void set_interp(AppState& s, const std::vector<int>& keys, Interp mode);
/// Sets the frame rate (one of kTimelineRates; one undo step) and snaps the playhead to it.
void set_fps(AppState& s, double fps);

/// True while the timeline changes the pose frame after frame (playing, scrubbing, dragging
/// keys): costly extras (the portrait's outline) wait until it stops.
bool timeline_moving(const AppState& s);
/// Returns the weights the timeline gives at t (src/mien/anim's evaluate on the keys).
Eigen::VectorXd timeline_weights(const AppState& s, double t);
/// Moves the playhead to t (clamped at 0, snapped to a frame) and shows that frame's pose.
void seek(AppState& s, double t);
/// Poses every face for the playhead's frame (when there are keys; not an undo step): on a
/// key while stopped, the key's own portrait, pins and weights; elsewhere (and playing) the
/// interpolated weights and the posed face's own portrait. Does nothing without keys.
void show_frame(AppState& s, bool force = false);
/// Starts / stops playback (from 0 when the playhead is at the end).
void toggle_playback(AppState& s);
/// Advances playback by dt seconds of wall time (one frame when fixed_step), looping or
/// stopping at the end, and shows the new frame.
void tick_playback(AppState& s, double dt);
/// Seconds of wall time from now until playback's next animation frame is due, when
/// `since_tick` seconds have passed since the last tick_playback: the main loop waits that long
/// (for input or the frame) instead of rendering the frame in hand again. 0 when the frame is
/// due already, on the first frame of playback, with fixed_step, or when not playing.
double playback_wait(const AppState& s, double since_tick);
/// Once per frame: an edit made elsewhere stops playback and, with auto-key on, keys the new
/// pose at the playhead (in the edit's own undo step, once a drag is released).
void timeline_after_edits(AppState& s);

/// Writes the animation: OUT.csv (Live Link Face, the doc's fps) or OUT.glb for each chosen
/// face (OUT for the first; after it OUT's stem + "_<name>.glb" for a character, name its file's
/// stem as character_mesh_name makes it, or + "_face<i>.glb" for built-in face i), with the writers
/// and options of `mien animate`. The keys' weights are mapped to ARKit per key, then sampled
/// (src/mien/anim), as `mien animate` does with the same keys. Every file is made before any
/// is written; throws InvalidInput (no keys, no face chosen, a bad extension). Returns the files.
std::vector<std::string> export_animation(const AppState& s, const std::string& out, const std::vector<int>& faces);
/// The files export_animation(s, out, faces) writes, in its order (nothing is written).
std::vector<std::string> animation_files(const AppState& s, const std::string& out, const std::vector<int>& faces);
/// The keys as `mien animate` KEYS.json (ARKit camelCase names, the 50 one-sided and the 2
/// averaged), so the command line makes the same file.
nlohmann::json keys_json_for_cli(const AppState& s);

// ---- sessions ------------------------------------------------------------------------------

/// {"fps": 30, "keys": [{"time", "interp", "weights": [E], "portrait": [2P], "pins": [...]}]}.
nlohmann::json animation_json(const Animation& a);
/// Parses animation_json's form; throws InvalidInput naming `name` and the key. `num_points`:
/// portrait points (0: unchecked); `num_weights`: weights per key (0: any, the same in all).
Animation parse_animation(const nlohmann::json& j, int num_points, int num_weights, const std::string& name);
/// The timeline part of --state-out: playhead, frame, playing, the current weights, the keys.
nlohmann::json timeline_state_json(const AppState& s);

// ---- the panel (Dear ImGui; timeline_panel.cpp) -------------------------------------------

/// Height the timeline strip takes under the faces (pixels) in a column `width` pixels wide: its
/// header wraps to as many rows as its controls need there.
float timeline_height(const AppState& s, float width);
/// Draws the timeline: controls (play, set key, delete, auto-key, fps, loop, interpolation,
/// time) and the track (ruler, keys as diamonds, the playhead); handles its mouse input and
/// advances playback. Call once per frame inside the faces column.
void draw_timeline(AppState& s);
/// The line over the lane: time, frame, keys, and the ARKit name of the weight drawn on it.
std::string playhead_info(const AppState& s);
/// K, Space, Delete/Backspace, Ctrl+C/Ctrl+V, Ctrl+E (export), Left/Right (a frame),
/// Shift+Left/Right (the previous/next key). Skipped while a text field has the keyboard or a
/// popup is open.
void handle_timeline_shortcuts(AppState& s);
/// The File → Export animation… dialog (open it with TimelineUi::export_open).
void draw_export_animation_dialog(AppState& s);

}  // namespace mien::studio
