#pragma once
// The studio's panels, each a free function drawing one part of the window from an AppState
// (Dear ImGui, immediate mode). They need an ImGui context and frame, nothing else: tests run
// them under a null context (no GPU).
#include <imgui.h>

#include <vector>

#include "app_state.h"

namespace mien::studio {

/// Draws the whole window: menu bar, the three resizable panels (library, portrait, faces),
/// the status line and any dialog; handles the keyboard shortcuts (Ctrl+Z, Ctrl+Shift+Z,
/// Ctrl+Y, Ctrl+S, Ctrl+O, F, Escape). Fills the display (io.DisplaySize).
void draw_studio(AppState& s);

/// The component library: thumbnails by category; a click (or a drag onto the portrait) swaps
/// that part of the portrait. Says so when the database has no library.
void draw_library_panel(AppState& s);

/// The portrait with its control points: click selects, shift-click / box-drag add, dragging
/// moves the selection (the faces follow during the drag); toggles and Reset above it.
void draw_portrait_panel(AppState& s);

/// The faces side by side (s.faces_texture, drawn by the renderer into s.faces_rect): add /
/// remove faces, orbit (left drag), pan (middle or shift drag), zoom (wheel), wireframe, markers.
void draw_faces_panel(AppState& s);

/// The status line: frame and query times, the frames used and their weights, the distance to
/// the data and the ghost's, a warning on its own row while far from the data, the notice while
/// it shows (notify: a few seconds; a job's progress while it runs).
/// Wraps to the window's width.
void draw_status_line(AppState& s);
/// The status line's height (pixels) at a width, wrapped as draw_status_line draws it.
float status_line_height(const AppState& s, float width);
/// The status line's second part as drawn at a width: the far warning and the shown notice, the
/// notice whole when it fits the rows reserved for it, else cut from the left ("...").
std::string status_message(const AppState& s, float width);

/// Draws a line through pts with a width (pixels) per point, closed or not, as one triangle strip
/// (6 triangles a segment): the width less 0.2 px (at least 0.8) at full colour, a 1-pixel
/// anti-aliased fringe each side, mitred joints (at most twice), round ends on an open line wider
/// than 1.6 px.
void stroke_strip(ImDrawList* dl, const std::vector<ImVec2>& pts, const std::vector<float>& wid, bool closed, ImU32 col);

/// The points of a line (pts, a width per point in wid, pixels) to keep so that every point left
/// out lies within `tol` pixels of the line through the kept ones, and its half-width within
/// `tol` of the one interpolated there (Douglas–Peucker on position and half-width): indices,
/// ascending, the first and last always kept. tol <= 0 keeps every point. The portrait's curves
/// are sampled every ~2 px; while they move they are drawn through these (llvmpipe's cost for
/// the portrait follows its triangle count), and whole again at rest.
std::vector<int> simplified_line(const std::vector<ImVec2>& pts, const std::vector<float>& wid, float tol);

/// Opens a file dropped on the window by what it is: a photo (the reference photo), a head mesh
/// or rig (a character), a session (.json, or a file starting with '{'). Anything else throws
/// InvalidInput naming the file and what the studio opens (a Live Link take is mien animate's).
void open_dropped(AppState& s, const std::string& path);

/// Continues the row when an item of `width` pixels still fits in the window, else wraps.
void same_line_if_fits(float width);
/// The width ImGui gives a Button / Checkbox with this label (for same_line_if_fits).
float button_width(const char* label);
float checkbox_width(const char* label);

/// Handles the keyboard shortcuts (skipped while a text field has the keyboard).
void handle_shortcuts(AppState& s);

/// Applies the studio's colours and spacing to the current ImGui style.
void apply_studio_style();

/// Adds the studio's UI font (DejaVu Sans 15 px, when installed; ImGui's own font otherwise) to the
/// current context's atlas, before it is built, with the glyphs of studio_glyph_ranges: the app and
/// the headless tests lay the panels out with the same widths.
void load_studio_font();
/// Returns the glyph ranges the studio's text uses (zero-terminated pairs): Latin-1 and the signs
/// past it (… → – Σ ≤).
const ImWchar* studio_glyph_ranges();

/// The export animation dialog's line about what will be written (timeline_panel.cpp): "3 keys,
/// 30 fps, 2.00 s", or for one key "1 key: one pose, no animation" (what the file then holds).
std::string export_summary(const Animation& a);
/// The notice of an animation export: every file written, the first by its path, the others (one
/// per further face, in the same folder) by name: "exported the animation: DIR/a.glb, a_face1.glb".
std::string exported_animation_notice(const std::vector<std::string>& files);

/// The colour behind the panels (the main window draws no background; clear to this).
inline constexpr float kBackground[3] = {0.105f, 0.11f, 0.125f};

}  // namespace mien::studio
