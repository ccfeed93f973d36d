#pragma once
// Scripted input for mien-studio --script: a JSON list of input events replayed through the
// real input path (the GLFW backend's callbacks, one event per frame), plus waits and screenshots.
#include <string>
#include <vector>

namespace mien::studio {

struct AppState;

/// Where a mouse_move goes: absolute window pixels, or relative to a named widget's rectangle
/// (fx, fy in [0,1] of it), to a portrait point's current screen position, or to the last position.
struct ScriptTarget {
  enum Kind { Pixels, Widget, Point, Relative } kind = Pixels;
  double x = 0, y = 0;        ///< pixels (Pixels), fractions (Widget) or offsets (Point, Relative).
  std::string widget;         ///< Widget: a key of AppState::widgets.
  int point = -1;             ///< Point: a portrait point index.
};

struct ScriptEvent {
  /// MouseDownAt: the cursor moves to the target and the left button goes down in the same
  /// frame (a fast user between two frames). KeyTap: the chord pressed and released within one
  /// frame (a quick Ctrl+Z).
  enum Type { MouseMove, MouseDown, MouseUp, MouseDownAt, Key, KeyDown, KeyUp, KeyTap, Wheel, Text, Drop, WaitFrames,
              Screenshot, SaveState, WaitJobs, WaitSeconds } type;
  ScriptTarget target;  ///< MouseMove, MouseDownAt.
  int button = 0;       ///< MouseDown/Up: 0 left, 1 right, 2 middle.
  int key = 0;          ///< Key/KeyDown/KeyUp: GLFW key code.
  int mods = 0;         ///< Key: GLFW modifier bits (ctrl, shift, alt).
  double amount = 0;    ///< Wheel: vertical scroll steps (positive: away from the user).
  int frames = 0;       ///< WaitFrames; WaitJobs: seconds at most; WaitSeconds: seconds.
  std::string text;     ///< Text (typed characters), Drop (a path), Screenshot / SaveState (a file name).
};

/// Parses a key chord such as "ctrl+shift+z", "f", "escape", "left_shift" into a GLFW key code
/// and modifier bits. Throws InvalidInput on an unknown name.
void parse_key(const std::string& chord, int& key, int& mods);

/// Parses script text: a JSON array of events, or {"events": [...]}. Each event is one object
/// with one of the keys mouse_move, mouse_move_rel, mouse_down, mouse_up, mouse_down_at, key, key_down, key_up, key_tap,
/// wheel, text, drop, wait_frames, wait_jobs, wait_seconds, screenshot, save_state (and an optional "comment"). Throws InvalidInput
/// naming `name` and the event index on anything else.
std::vector<ScriptEvent> parse_script(const std::string& text, const std::string& name);

/// Returns the window pixel position a target resolves to, given the state and the mouse's
/// current position.
void resolve_target(const ScriptTarget& t, const AppState& s, double mouse_x, double mouse_y, double& x, double& y);

}  // namespace mien::studio
