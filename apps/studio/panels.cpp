#include "panels.h"

#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "mien/core/errors.h"
#include "mien/draw/draw.h"
#include "mien/io/path.h"
#include "mien/library/library.h"
#include "mien/propagation/propagation.h"
#include "character_panel.h"
#include "photo_panel.h"
#include "session.h"
#include "timeline.h"

namespace mien::studio {

void same_line_if_fits(float width) {
  const float right = ImGui::GetItemRectMax().x + ImGui::GetStyle().ItemSpacing.x + width;
  if (right < ImGui::GetWindowPos().x + ImGui::GetWindowContentRegionMax().x) ImGui::SameLine();
}

float button_width(const char* label) { return ImGui::CalcTextSize(label).x + 2 * ImGui::GetStyle().FramePadding.x; }

float checkbox_width(const char* label) {
  return ImGui::GetFrameHeight() + ImGui::GetStyle().ItemInnerSpacing.x + ImGui::CalcTextSize(label).x;
}

// One variable-width line as a single strip: at each point a full-colour core of the width less
// 0.2 px (at least 0.8 px) and a 1-pixel anti-aliased fringe on each side, mitred joints (at most
// 2×). A segment is 6 triangles; a quad per segment and a disc per joint were ~38, and llvmpipe's
// cost for the portrait follows its triangle count. (The core's extra 0.4 px a side keeps the ink's
// weight: the overlapping quads' fringes drew thin lines darker than their width.)
void stroke_strip(ImDrawList* dl, const std::vector<ImVec2>& pts, const std::vector<float>& wid, bool closed,
                  ImU32 col) {
  std::vector<ImVec2> p;
  std::vector<float> w;
  for (size_t i = 0; i < pts.size(); ++i) {  // coincident points would have no direction
    if (!p.empty() && std::abs(pts[i].x - p.back().x) + std::abs(pts[i].y - p.back().y) < 1e-4f) continue;
    p.push_back(pts[i]), w.push_back(wid[i]);
  }
  if (closed && p.size() > 2 && std::abs(p[0].x - p.back().x) + std::abs(p[0].y - p.back().y) < 1e-4f) p.pop_back(), w.pop_back();
  const int n = static_cast<int>(p.size());
  if (n < 2) return;
  closed = closed && n > 2;
  const int segs = closed ? n : n - 1;
  std::vector<ImVec2> sn(segs);  // unit normals of the segments
  for (int k = 0; k < segs; ++k) {
    const ImVec2 d(p[(k + 1) % n].x - p[k].x, p[(k + 1) % n].y - p[k].y);
    const float len = std::sqrt(d.x * d.x + d.y * d.y);
    sn[k] = ImVec2(-d.y / len, d.x / len);
  }
  const ImU32 clear = col & ~IM_COL32_A_MASK;
  dl->PrimReserve(6 * 3 * segs, 4 * n);
  const ImDrawIdx base = static_cast<ImDrawIdx>(dl->_VtxCurrentIdx);
  const ImVec2 uv = ImGui::GetFontTexUvWhitePixel();
  for (int i = 0; i < n; ++i) {
    const bool end = !closed && (i == 0 || i == n - 1);
    const ImVec2 b = sn[end && i == n - 1 ? segs - 1 : i % segs];
    const ImVec2 a = end ? b : sn[(i + segs - 1) % segs];
    ImVec2 m(a.x + b.x, a.y + b.y);
    const float ml = std::sqrt(m.x * m.x + m.y * m.y);
    m = ml < 1e-6f ? b : ImVec2(m.x / ml, m.y / ml);
    const float mitre = 1.0f / std::max(0.5f, m.x * b.x + m.y * b.y);
    const float core = (std::max(0.0f, (w[i] - 1.0f) / 2) + 0.4f) * mitre, outer = core + mitre;
    dl->PrimWriteVtx(ImVec2(p[i].x + m.x * outer, p[i].y + m.y * outer), uv, clear);
    dl->PrimWriteVtx(ImVec2(p[i].x + m.x * core, p[i].y + m.y * core), uv, col);
    dl->PrimWriteVtx(ImVec2(p[i].x - m.x * core, p[i].y - m.y * core), uv, col);
    dl->PrimWriteVtx(ImVec2(p[i].x - m.x * outer, p[i].y - m.y * outer), uv, clear);
  }
  for (int k = 0; k < segs; ++k) {
    const int i = 4 * k, j = 4 * ((k + 1) % n);
    for (int q = 0; q < 3; ++q) {
      const ImDrawIdx a = base + i + q, b = base + i + q + 1, c = base + j + q + 1, d = base + j + q;
      dl->PrimWriteIdx(a), dl->PrimWriteIdx(b), dl->PrimWriteIdx(c);
      dl->PrimWriteIdx(a), dl->PrimWriteIdx(c), dl->PrimWriteIdx(d);
    }
  }
  if (!closed)  // round ends, as the discs at every joint gave
    for (int i : {0, n - 1})
      if (w[i] > 1.6f) dl->AddCircleFilled(p[i], w[i] / 2, col, 10);
}

std::vector<int> simplified_line(const std::vector<ImVec2>& pts, const std::vector<float>& wid, float tol) {
  const int n = static_cast<int>(pts.size());
  std::vector<int> keep;
  if (tol <= 0 || n < 3) {
    for (int i = 0; i < n; ++i) keep.push_back(i);
    return keep;
  }
  std::vector<char> kept(n, 0);
  kept[0] = kept[n - 1] = 1;
  std::vector<std::pair<int, int>> todo = {{0, n - 1}};
  while (!todo.empty()) {
    const auto [a, b] = todo.back();
    todo.pop_back();
    const ImVec2 d(pts[b].x - pts[a].x, pts[b].y - pts[a].y);
    const float len2 = d.x * d.x + d.y * d.y;
    float worst = tol;
    int at = -1;
    for (int i = a + 1; i < b; ++i) {
      const ImVec2 q(pts[i].x - pts[a].x, pts[i].y - pts[a].y);
      const float t = len2 > 0 ? std::clamp((q.x * d.x + q.y * d.y) / len2, 0.0f, 1.0f) : 0.0f;
      const float ex = q.x - t * d.x, ey = q.y - t * d.y;  // distance to the segment a–b
      const float ew = std::abs(wid[i] - (wid[a] + t * (wid[b] - wid[a]))) / 2;
      const float e = std::max(std::sqrt(ex * ex + ey * ey), ew);
      if (e > worst) worst = e, at = i;
    }
    if (at < 0) continue;
    kept[at] = 1;
    todo.push_back({a, at});
    todo.push_back({at, b});
  }
  for (int i = 0; i < n; ++i)
    if (kept[i]) keep.push_back(i);
  return keep;
}

namespace {

// Key codes as the GLFW backend stores them in io.KeysDown (GLFW letter codes are ASCII).
constexpr int kKeyEscape = 256, kKeyHome = 268, kKeyF = 'F', kKeyO = 'O', kKeyS = 'S', kKeyY = 'Y', kKeyZ = 'Z', kKeyA = 'A';

const ImU32 kPaper = IM_COL32(246, 243, 236, 255);
const ImU32 kInk = IM_COL32(32, 36, 44, 255);
const ImU32 kGhost = IM_COL32(40, 140, 170, 90);
const ImU32 kPoint = IM_COL32(52, 110, 200, 255);
const ImU32 kSelected = IM_COL32(255, 138, 0, 255);
const ImU32 kHover = IM_COL32(255, 190, 90, 255);

ImVec2 v2(const Eigen::Vector2d& p) { return ImVec2(static_cast<float>(p.x()), static_cast<float>(p.y())); }

void remember(AppState& s, const std::string& name) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  s.widgets[name] = Rect{a.x, a.y, b.x - a.x, b.y - a.y};
}

// Triangulates a simple polygon by ear clipping and fills it (ImGui only fills convex shapes).
void fill_polygon(ImDrawList* dl, const std::vector<ImVec2>& poly, ImU32 col) {
  const int n = static_cast<int>(poly.size());
  if (n < 3) return;
  double area = 0;
  for (int i = 0; i < n; ++i) area += poly[i].x * poly[(i + 1) % n].y - poly[(i + 1) % n].x * poly[i].y;
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = area > 0 ? i : n - 1 - i;
  auto cross = [](ImVec2 a, ImVec2 b, ImVec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); };
  int guard = 0;
  while (idx.size() > 3 && guard++ < 4 * n * n) {
    bool clipped = false;
    const int m = static_cast<int>(idx.size());
    for (int i = 0; i < m; ++i) {
      const ImVec2 a = poly[idx[(i + m - 1) % m]], b = poly[idx[i]], c = poly[idx[(i + 1) % m]];
      if (cross(a, b, c) <= 0) continue;  // reflex corner
      bool inside = false;
      for (int k = 0; k < m && !inside; ++k) {
        const ImVec2 p = poly[idx[k]];
        if (k == i || k == (i + 1) % m || k == (i + m - 1) % m) continue;
        inside = cross(a, b, p) > 0 && cross(b, c, p) > 0 && cross(c, a, p) > 0;
      }
      if (inside) continue;
      dl->AddTriangleFilled(a, b, c, col);
      idx.erase(idx.begin() + i);
      clipped = true;
      break;
    }
    if (!clipped) break;  // degenerate: give up on the rest
  }
  if (idx.size() == 3) dl->AddTriangleFilled(poly[idx[0]], poly[idx[1]], poly[idx[2]], col);
}

// Draws strokes (portrait space, cm) with their varying widths; `map` takes cm to pixels.
template <class Map>
// tol > 0: each line through simplified_line's points (a portrait that moves).
void draw_strokes(ImDrawList* dl, const std::vector<Stroke>& strokes, const Map& map, double px_per_cm, ImU32 col,
                  float min_width = 0.8f, float tol = 0) {
  for (const Stroke& st : strokes) {
    const int n = static_cast<int>(st.points.size());
    if (n < 2) continue;
    std::vector<ImVec2> p(n);
    std::vector<float> w(n);
    for (int i = 0; i < n; ++i) {
      p[i] = map(st.points[i]);
      w[i] = std::max(min_width, static_cast<float>(st.widths[i] * px_per_cm));
    }
    if (tol > 0) {
      const std::vector<int> keep = simplified_line(p, w, tol);
      for (size_t k = 0; k < keep.size(); ++k) p[k] = p[keep[k]], w[k] = w[keep[k]];
      p.resize(keep.size()), w.resize(keep.size());
    }
    if (st.filled) {  // no anti-aliased fringes on the inner triangle edges (they show as hatching)
      const ImDrawListFlags flags = dl->Flags;
      dl->Flags &= ~ImDrawListFlags_AntiAliasedFill;
      fill_polygon(dl, p, col);
      dl->Flags = flags;
    }
    stroke_strip(dl, p, w, st.closed, col);
  }
}

bool contains(const std::vector<int>& v, int x) { return std::binary_search(v.begin(), v.end(), x); }

void set_selection(AppState& s, std::vector<int> sel) {
  std::sort(sel.begin(), sel.end());
  sel.erase(std::unique(sel.begin(), sel.end()), sel.end());
  s.selection = std::move(sel);
}

// The portrait view: the neutral portrait's drawing, fitted into the canvas with a margin.
PortraitView fit_view(const AppState& s, const Rect& canvas) {
  static const Database* cached_db = nullptr;
  static Eigen::AlignedBox2d box;
  static double grow = 1.45;
  if (cached_db != s.db) {
    box = stroke_bounds(feature_strokes(s.db->neutral_portrait, s.db->portrait_layout));
    try {  // the whole head's outline on the neutral face, when the drawing can make it
      const Drawing d = draw_portrait(s.db->neutral_portrait, s.db->portrait_layout, s.kit->neutral().V,
                                      skin_triangles(s.kit->neutral()));
      box.extend(stroke_bounds(d.strokes));
      grow = 1.06;
    } catch (const std::exception&) {
    }
    cached_db = s.db;
  }
  PortraitView v;
  v.canvas = canvas;
  const Eigen::Vector2d size = box.sizes() * grow;  // room to drag past the rest pose
  v.scale = std::max(1e-3, std::min(canvas.w / size.x(), canvas.h / size.y()));
  const Eigen::Vector2d c = box.center();
  v.origin = {canvas.x + canvas.w / 2 - v.scale * c.x(), canvas.y + canvas.h / 2 + v.scale * c.y()};
  return v;
}


void open_dialog(AppState& s, const std::string& which) {
  s.dialog = which;
  s.path_input = which == "export" ? s.export_dir : s.session_path;
}

void save_now(AppState& s) {
  guarded(s, [&] {
    save_session(s, s.session_path);
    notify(s, "saved " + s.session_path);
  });
}

void draw_dialogs(AppState& s) {
  if (!s.dialog.empty()) {
    ImGui::OpenPopup(s.dialog == "open"      ? "Open session"
                     : s.dialog == "save_as" ? "Save session as"
                     : s.dialog == "photo"   ? "Open reference photo"
                                             : "Export");
    s.dialog.clear();
  }
  auto path_dialog = [&](const char* title, const char* label, const char* button, auto&& action) {
    ImGui::SetNextWindowSize(ImVec2(560, 0), ImGuiCond_Appearing);
    if (!ImGui::BeginPopupModal(title, nullptr, ImGuiWindowFlags_NoSavedSettings)) return;
    ImGui::TextUnformatted(label);
    ImGui::SetNextItemWidth(-1);
    // The modal auto-fits its height, so it is hidden on its first frame and a focus request
    // made then is lost: ask until the field has the keyboard.
    if (ImGui::IsWindowAppearing() || !ImGui::IsAnyItemActive()) ImGui::SetKeyboardFocusHere();
    bool enter = ImGui::InputText("##path", &s.path_input, ImGuiInputTextFlags_EnterReturnsTrue);
    // Enter confirms even when the field does not hold the keyboard.
    enter = enter || ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Enter), false) ||
            ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_KeyPadEnter), false);
    if (ImGui::Button(button, ImVec2(120, 0)) || enter) {
      guarded(s, [&] { action(s.path_input); });
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Cancel", ImVec2(120, 0)) || ImGui::IsKeyPressed(kKeyEscape)) ImGui::CloseCurrentPopup();
    ImGui::EndPopup();
  };
  path_dialog("Open session", "Session file (JSON) to open:", "Open", [&](const std::string& p) {
    open_session(s, p);
    notify(s, "opened " + p);
  });
  path_dialog("Open reference photo", "Photo of a face (JPEG, PNG, BMP) to pose from:", "Open",
              [&](const std::string& p) { start_open_photo(s, p); });
  path_dialog("Save session as", "Save the session (portrait, faces, toggles) to:", "Save", [&](const std::string& p) {
    save_session(s, p);
    s.session_path = p;
    notify(s, "saved " + p);
  });
  path_dialog("Export", "Export the posed faces (OBJ), the portrait (SVG) and the weights (Live Link CSV) into:",
              "Export", [&](const std::string& p) {
                const auto files = export_all(s, p);
                s.export_dir = p;
                notify(s, "exported " + std::to_string(files.size()) + " files to " + p);
              });
  if (!s.error.empty() && !ImGui::IsPopupOpen("Error")) ImGui::OpenPopup("Error");
  // Sized to its text every frame: a longer error replacing a shorter one while it is open must
  // not hide OK under a scrollbar.
  if (ImGui::BeginPopupModal("Error", nullptr, ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_AlwaysAutoResize)) {
    s.widgets["error/window"] = Rect{ImGui::GetWindowPos().x, ImGui::GetWindowPos().y, ImGui::GetWindowSize().x,
                                     ImGui::GetWindowSize().y};
    ImGui::PushTextWrapPos(ImGui::GetCursorPosX() + 500);
    // --script mode has printed and cleared s.error already (print_script_error): its text stays.
    ImGui::TextUnformatted(s.error.empty() ? s.last_error.c_str() : s.error.c_str());
    ImGui::PopTextWrapPos();
    ImGui::Spacing();
    ImGui::PushTextWrapPos(ImGui::GetCursorPosX() + 500);
    ImGui::TextDisabled("%s", error_outcome_text(s).c_str());
    ImGui::PopTextWrapPos();
    const bool ok = ImGui::Button("OK", ImVec2(120, 0));
    s.widgets["error/ok"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                 ImGui::GetItemRectSize().y};
    // Not on its first frame: the Enter that confirmed a path dialog whose action failed is still
    // pressed then, and would dismiss the error unseen.
    const bool enter = !ImGui::IsWindowAppearing() && (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Enter), false) ||
                                                       ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_KeyPadEnter), false));
    if (ok || enter || ImGui::IsKeyPressed(kKeyEscape)) {
      if (!s.error.empty()) s.last_error = std::move(s.error);
      s.error.clear();
      ImGui::CloseCurrentPopup();
    }
    ImGui::EndPopup();
  }
}

// Esc closes an open menu, as it closes the dialogs (ImGui closes popups on Esc only with
// keyboard navigation on, which the studio leaves off: its arrows and Space are the timeline's).
void close_menu_on_escape() {
  if (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape), false)) ImGui::CloseCurrentPopup();
}

void draw_menu(AppState& s) {
  if (!ImGui::BeginMenuBar()) return;
  if (ImGui::BeginMenu("File")) {
    close_menu_on_escape();
    if (ImGui::MenuItem("Open session...", "Ctrl+O")) open_dialog(s, "open");
    if (ImGui::MenuItem("Save session", "Ctrl+S")) save_now(s);
    if (ImGui::MenuItem("Save session as...")) open_dialog(s, "save_as");
    ImGui::Separator();
    if (ImGui::MenuItem("Open reference photo...")) open_dialog(s, "photo");
    draw_character_menu_items(s);  // character_panel.cpp
    ImGui::Separator();
    if (ImGui::MenuItem("Export faces, portrait, weights...")) open_dialog(s, "export");
    remember(s, "menu/export");
    if (ImGui::MenuItem("Export animation...", "Ctrl+E")) s.timeline.export_open = true;
    ImGui::Separator();
    if (ImGui::MenuItem("Quit")) s.quit = true;
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Edit")) {
    close_menu_on_escape();
    if (ImGui::MenuItem("Undo", "Ctrl+Z", false, !s.undo_stack.empty())) guarded(s, [&] { undo(s); });
    if (ImGui::MenuItem("Redo", "Ctrl+Shift+Z", false, !s.redo_stack.empty())) guarded(s, [&] { redo(s); });
    ImGui::Separator();
    if (ImGui::MenuItem("Select all", "Ctrl+A")) {
      std::vector<int> all(s.db->num_points());
      for (int i = 0; i < s.db->num_points(); ++i) all[i] = i;
      s.selection = all;
    }
    if (ImGui::MenuItem("Clear selection", "Esc")) s.selection.clear();
    if (ImGui::MenuItem("Reset to neutral")) guarded(s, [&] { reset_to_neutral(s); });
    ImGui::Separator();
    Toggles t = s.doc.toggles;
    ImGui::MenuItem("Hold pinned regions", nullptr, &t.hold_pinned);
    remember(s, "menu/hold_pinned");
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip("A region whose points are all pinned (Pin region) keeps its face, depth included, as it was "
                        "posed while you edit other regions");
    if (!(t == s.doc.toggles)) guarded(s, [&] { set_toggles(s, t); });
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("View")) {
    close_menu_on_escape();
    Toggles t = s.doc.toggles;
    ImGui::MenuItem("Nearest frames' portraits", nullptr, &t.show_neighbors);
    ImGui::MenuItem("Wireframe", nullptr, &t.wireframe);
    ImGui::MenuItem("Markers", nullptr, &t.show_markers);
    if (!(t == s.doc.toggles)) guarded(s, [&] { set_toggles(s, t); });
    ImGui::Separator();
    if (ImGui::MenuItem("Frame all", "F")) frame_all(s);
    if (ImGui::MenuItem("Front view", "Home")) front_view(s);
    ImGui::EndMenu();
  }
  ImGui::EndMenuBar();
}

}  // namespace

void open_dropped(AppState& s, const std::string& path) {
  if (is_image_path(path)) {
    start_open_photo(s, path);  // a photo to pose from (read on a worker thread)
    return;
  }
  if (is_character_path(path)) {  // a head mesh or a rig: a character (fitted in the background)
    open_character(s, path);
    return;
  }
  // A session is JSON: by its extension, or (a session saved under another name) its first
  // character. Anything else would only fail as "not JSON" at some column.
  const std::string ext = lower_extension(path);
  bool session = ext == ".json";
  if (!session) {
    std::ifstream in(path, std::ios::binary);
    char c = 0;
    while (in.get(c) && std::isspace(static_cast<unsigned char>(c))) {
    }
    if (!in && !std::filesystem::is_regular_file(path))
      throw IoError(path + ": cannot read the file (no such file, or not a regular file)");
    session = in && c == '{';
  }
  if (!session) {
    std::string what = path + ": not a file the studio opens (a session .json, a head mesh or rig .obj .glb .fbx …, "
                              "or a photo .jpg .png)";
    const std::string name = std::filesystem::path(path).filename().string();
    if (ext == ".csv" || (ext == ".gz" && name.size() > 7 && name.substr(name.size() - 7) == ".csv.gz"))
      what += "; a Live Link take is played by mien animate --weights";
    throw InvalidInput(what);
  }
  open_session(s, path);
  notify(s, "opened " + path);
}

const ImWchar* studio_glyph_ranges() {
  // Latin-1 (ImGui's default) and the signs mien's own messages and menus use: – — ‖ … (General
  // Punctuation), → (Arrows), Σ ≤ ≥ (Greek, Mathematical Operators). With the default ranges they
  // drew as '?' ("a head mesh or rig .obj .glb .fbx ?", "File ? Open reference photo?").
  static const ImWchar ranges[] = {0x0020, 0x00FF, 0x0370, 0x03FF, 0x2000, 0x206F, 0x2190, 0x21FF, 0x2200, 0x22FF, 0};
  return ranges;
}

void load_studio_font() {
  const char* font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  if (std::filesystem::exists(font))
    ImGui::GetIO().Fonts->AddFontFromFileTTF(font, 15.0f, nullptr, studio_glyph_ranges());
}

void apply_studio_style() {
  ImGui::StyleColorsDark();
  ImGuiStyle& st = ImGui::GetStyle();
  st.WindowRounding = 0;
  st.ChildRounding = 6;
  st.FrameRounding = 4;
  st.PopupRounding = 6;
  st.GrabRounding = 4;
  st.FramePadding = ImVec2(8, 4);
  st.ItemSpacing = ImVec2(8, 6);
  st.WindowPadding = ImVec2(10, 8);
  st.CellPadding = ImVec2(6, 4);
  ImVec4* c = st.Colors;
  c[ImGuiCol_WindowBg] = ImVec4(0.105f, 0.11f, 0.125f, 1);
  c[ImGuiCol_ChildBg] = ImVec4(0, 0, 0, 0);  // no fill: a software renderer pays per pixel
  c[ImGuiCol_MenuBarBg] = ImVec4(0.085f, 0.09f, 0.10f, 1);
  c[ImGuiCol_FrameBg] = ImVec4(0.20f, 0.21f, 0.24f, 1);
  c[ImGuiCol_Button] = ImVec4(0.22f, 0.24f, 0.28f, 1);
  c[ImGuiCol_ButtonHovered] = ImVec4(0.30f, 0.42f, 0.62f, 1);
  c[ImGuiCol_ButtonActive] = ImVec4(0.26f, 0.48f, 0.80f, 1);
  c[ImGuiCol_CheckMark] = ImVec4(1.0f, 0.62f, 0.16f, 1);
  c[ImGuiCol_Header] = ImVec4(0.24f, 0.30f, 0.40f, 1);
  c[ImGuiCol_HeaderHovered] = ImVec4(0.30f, 0.42f, 0.62f, 1);
  c[ImGuiCol_Separator] = ImVec4(0.25f, 0.26f, 0.30f, 1);
  c[ImGuiCol_TableBorderLight] = ImVec4(0.25f, 0.26f, 0.30f, 1);
}

void handle_shortcuts(AppState& s) {
  const ImGuiIO& io = ImGui::GetIO();
  if (io.WantTextInput || ImGui::IsPopupOpen(nullptr, ImGuiPopupFlags_AnyPopupId)) return;
  if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyZ, false)) {
    guarded(s, [&] { io.KeyShift ? redo(s) : undo(s); });
  } else if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyY, false)) {
    guarded(s, [&] { redo(s); });
  } else if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyS, false)) {
    save_now(s);
  } else if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyO, false)) {
    open_dialog(s, "open");
  } else if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyA, false)) {
    std::vector<int> all(s.db->num_points());
    for (int i = 0; i < s.db->num_points(); ++i) all[i] = i;
    s.selection = all;
  } else if (!io.KeyCtrl && ImGui::IsKeyPressed(kKeyF, false)) {
    frame_all(s);
  } else if (!io.KeyCtrl && ImGui::IsKeyPressed(kKeyHome, false)) {
    front_view(s);
  } else if (ImGui::IsKeyPressed(kKeyEscape, false)) {
    s.selection.clear();
  }
}

void draw_studio(AppState& s) {
  const ImGuiIO& io = ImGui::GetIO();
  handle_shortcuts(s);
  handle_timeline_shortcuts(s);
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(io.DisplaySize);
  ImGui::PushStyleVar(ImGuiStyleVar_WindowBorderSize, 0);
  ImGui::Begin("##studio", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                   ImGuiWindowFlags_MenuBar | ImGuiWindowFlags_NoBringToFrontOnFocus |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoScrollbar |
                   ImGuiWindowFlags_NoBackground);  // the app clears to the window colour instead
  ImGui::PopStyleVar();
  draw_menu(s);
  // The status line's own height: it wraps (several faces' timings, the far warning), and
  // the panels give it the room, so nothing of it is cut off.
  const float status_h = status_line_height(s, ImGui::GetContentRegionAvail().x) + ImGui::GetStyle().ItemSpacing.y * 2 + 8;
  const float h = std::max(50.0f, ImGui::GetContentRegionAvail().y - status_h);
  if (ImGui::BeginTable("##panels", 3,
                        ImGuiTableFlags_Resizable | ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_NoSavedSettings,
                        ImVec2(0, h))) {
    ImGui::TableSetupColumn("Library", ImGuiTableColumnFlags_WidthStretch, 0.19f);
    ImGui::TableSetupColumn("Portrait", ImGuiTableColumnFlags_WidthStretch, 0.33f);
    ImGui::TableSetupColumn("Faces", ImGuiTableColumnFlags_WidthStretch, 0.48f);
    ImGui::TableNextRow(ImGuiTableRowFlags_None, h);
    ImGui::TableNextColumn();
    ImGui::BeginChild("##library", ImVec2(0, h - 4), false);
    draw_library_panel(s);
    ImGui::EndChild();
    ImGui::TableNextColumn();
    ImGui::BeginChild("##portrait", ImVec2(0, h - 4), false, ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
    {
      const auto t0 = std::chrono::steady_clock::now();
      const auto version = s.pose_version;
      draw_portrait_panel(s);
      s.status.portrait_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (s.pose_version != version) s.status.portrait_ms -= s.status.propagate_ms + s.status.update_ms;
    }
    ImGui::EndChild();
    ImGui::TableNextColumn();
    const float timeline_h = timeline_height(s, ImGui::GetContentRegionAvail().x);  // the timeline under the faces
    ImGui::BeginChild("##faces", ImVec2(0, h - 4 - timeline_h), false, ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
    draw_faces_panel(s);
    ImGui::EndChild();
    ImGui::BeginChild("##timeline", ImVec2(0, timeline_h - ImGui::GetStyle().ItemSpacing.y), false,
                      ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
    draw_timeline(s);
    ImGui::EndChild();
    ImGui::EndTable();
  }
  draw_status_line(s);
  ImGui::End();
  draw_character_panel(s);  // fits' progress, Open character, Landmarks mode
  draw_dialogs(s);
  draw_export_animation_dialog(s);
}

void draw_library_panel(AppState& s) {
  ImGui::TextUnformatted("Components");
  ImGui::Separator();
  const ComponentLibrary& lib = s.db->library;
  if (lib.empty()) {
    ImGui::PushTextWrapPos(0);
    ImGui::TextDisabled("This database has no component library. Rebuild it with a mien that fits one "
                        "(mien build-db) to pick eyes and mouths here.");
    ImGui::PopTextWrapPos();
    return;
  }
  ImGui::PushTextWrapPos(0);
  ImGui::TextDisabled("Click a part (or drag it onto the portrait) to swap it in.");
  ImGui::PopTextWrapPos();
  // Thumbnails: each component placed on the neutral portrait as a click places it (so a part
  // that sits higher or lower on the face shows so), only its own curves drawn.
  static const Database* cached = nullptr;
  static std::vector<std::vector<std::vector<Stroke>>> thumbs;
  static std::vector<Eigen::AlignedBox2d> boxes;
  if (cached != s.db) {
    thumbs.assign(lib.categories.size(), {});
    boxes.assign(lib.categories.size(), Eigen::AlignedBox2d());
    for (size_t c = 0; c < lib.categories.size(); ++c) {
      const auto& cat = lib.categories[c];
      std::vector<std::string> curves;
      for (int i : cat.points) curves.push_back(s.db->portrait_layout.points[i].curve);
      for (int j = 0; j < cat.centres.rows(); ++j) {
        const Eigen::RowVectorXd p =
            lib.place(s.db->neutral_portrait, static_cast<int>(c), j, s.db->neutral_portrait, s.db->portrait_layout);
        std::vector<Stroke> mine;
        for (Stroke& st : feature_strokes(p, s.db->portrait_layout)) {
          const bool own = std::find(curves.begin(), curves.end(), st.name) != curves.end() ||
                           (st.name.starts_with("iris_") &&
                            std::find(curves.begin(), curves.end(), "eye_" + st.name.substr(5)) != curves.end());
          if (own) mine.push_back(std::move(st));
        }
        boxes[c].extend(stroke_bounds(mine));
        thumbs[c].push_back(std::move(mine));
      }
    }
    cached = s.db;
  }
  const float avail = ImGui::GetContentRegionAvail().x;
  const int cols = std::max(3, static_cast<int>(avail / 72));
  // Fit the grid to the panel's height as well, so no scrollbar comes and goes (and moves it).
  const int rows = (static_cast<int>(lib.categories.front().centres.rows()) + cols - 1) / cols;
  const float per_cat = ImGui::GetContentRegionAvail().y / lib.categories.size() - ImGui::GetTextLineHeightWithSpacing() -
                        ImGui::GetStyle().ItemSpacing.y - 4;
  const float cell = std::max(24.0f, std::floor(std::min((avail - (cols - 1) * 6) / cols,
                                                         (per_cat / rows - ImGui::GetStyle().ItemSpacing.y) / 0.62f)));
  for (size_t c = 0; c < lib.categories.size(); ++c) {
    const auto& cat = lib.categories[c];
    std::string title = cat.name;
    std::replace(title.begin(), title.end(), '_', ' ');
    ImGui::Spacing();
    ImGui::TextUnformatted(title.c_str());
    const Eigen::AlignedBox2d& box = boxes[c];
    const double sc = 0.84 * std::min(cell / box.sizes().x(), cell * 0.62 / box.sizes().y());
    for (int j = 0; j < static_cast<int>(thumbs[c].size()); ++j) {
      if (j % cols) ImGui::SameLine(0, 6);
      ImGui::PushID(static_cast<int>(c * 100 + j));
      const ImVec2 p0 = ImGui::GetCursorScreenPos();
      const ImVec2 size(cell, std::floor(cell * 0.62f));
      const bool clicked = ImGui::InvisibleButton("##thumb", size);
      const bool hov = ImGui::IsItemHovered();
      remember(s, "library/" + cat.name + "/" + std::to_string(j));
      ImDrawList* dl = ImGui::GetWindowDrawList();
      dl->AddRectFilled(p0, ImVec2(p0.x + size.x, p0.y + size.y), hov ? IM_COL32(255, 250, 240, 255) : kPaper, 5);
      if (hov) dl->AddRect(p0, ImVec2(p0.x + size.x, p0.y + size.y), kSelected, 5, 0, 2);
      const Eigen::Vector2d ctr = box.center();
      auto map = [&](const Eigen::Vector2d& q) {
        return ImVec2(static_cast<float>(p0.x + size.x / 2 + sc * (q.x() - ctr.x())),
                      static_cast<float>(p0.y + size.y / 2 - sc * (q.y() - ctr.y())));
      };
      draw_strokes(dl, thumbs[c][j], map, sc, kInk, 0.7f);
      if (hov)
        ImGui::SetTooltip("%s #%d: %d database frames", title.c_str(), j + 1, cat.counts.empty() ? 0 : cat.counts[j]);
      if (ImGui::BeginDragDropSource(ImGuiDragDropFlags_None)) {
        const int payload[2] = {static_cast<int>(c), j};
        ImGui::SetDragDropPayload("MIEN_COMPONENT", payload, sizeof payload);
        ImGui::Text("%s #%d", title.c_str(), j + 1);
        ImGui::EndDragDropSource();
      }
      if (clicked) guarded(s, [&] { place_component(s, static_cast<int>(c), j); });
      ImGui::PopID();
    }
  }
}

void draw_portrait_panel(AppState& s) {
  const ImGuiIO& io = ImGui::GetIO();
  Toggles t = s.doc.toggles;
  const bool have_prop = !s.db->propagation.empty();
  if (!have_prop) ImGui::BeginDisabled();
  ImGui::Checkbox("Propagate", &t.propagation);
  if (!have_prop) ImGui::EndDisabled();
  remember(s, "portrait/propagate");
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip(have_prop ? "Propagation: moving points drags the rest of the face along (hierarchical PCA)"
                                : "This database has no propagation model");
  ImGui::SameLine(0, 4);
  if (!have_prop || !t.propagation) ImGui::BeginDisabled();
  static const std::string kScopes[] = {scope_name(PropagationScope::Region), scope_name(PropagationScope::Half),
                                        scope_name(PropagationScope::Face)};
  int scope = static_cast<int>(t.propagation_scope);
  ImGui::SetNextItemWidth(ImGui::CalcTextSize("region").x + ImGui::GetFrameHeight() + 2 * ImGui::GetStyle().FramePadding.x);
  if (ImGui::Combo("##scope", &scope, [](void*, int i, const char** out) { return *out = kScopes[i].c_str(), true; },
                   nullptr, 3))
    t.propagation_scope = static_cast<PropagationScope>(scope);
  if (!have_prop || !t.propagation) ImGui::EndDisabled();
  remember(s, "portrait/scope");
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("How far a move propagates: region (the moved part: an eye, a brow, a lip), half (the upper or "
                      "lower face, on the moved side only when the move is one-sided), or face (the whole face, as in "
                      "the paper)");
  same_line_if_fits(checkbox_width("Similar"));
  if (!have_prop || !t.propagation) ImGui::BeginDisabled();
  ImGui::Checkbox("Similar", &t.propagation_similar);
  if (!have_prop || !t.propagation) ImGui::EndDisabled();
  remember(s, "portrait/similar");
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("Propagate as the captured faces most like the points you hold move (the %d nearest frames), "
                      "not as the average face moves. With the half scope, the quickest way to copy a whole "
                      "expression (docs/ACCURACY.md)",
                      kLocalFrames);
  same_line_if_fits(checkbox_width("Symmetric"));
  ImGui::Checkbox("Symmetric", &t.symmetric);
  remember(s, "portrait/symmetric");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Symmetric editing: a move mirrors onto the other side of the face");
  same_line_if_fits(checkbox_width("Nearest"));
  ImGui::Checkbox("Nearest", &t.show_neighbors);
  remember(s, "portrait/nearest");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Show the nearest database frames' portraits, faintly");
  same_line_if_fits(checkbox_width("Outline"));
  ImGui::Checkbox("Outline", &t.outline);
  remember(s, "portrait/outline");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Draw the posed face's outline, jaw and nose lines (updated on release)");
  same_line_if_fits(button_width("Reset"));
  if (!(t == s.doc.toggles)) guarded(s, [&] { set_toggles(s, t); });
  if (ImGui::Button("Reset")) guarded(s, [&] { reset_to_neutral(s); });
  remember(s, "portrait/reset");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Reset the portrait to neutral and release every pin");
  same_line_if_fits(button_width("Release region"));  // was cut off in a 1024 px window
  if (s.selection.empty() || s.doc.pinned.empty()) ImGui::BeginDisabled();
  const bool release = ImGui::Button("Release region");
  if (s.selection.empty() || s.doc.pinned.empty()) ImGui::EndDisabled();
  remember(s, "portrait/release");
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("Release the pins of the selected points' regions (right-click a point releases it alone)");
  if (release) guarded(s, [&] { release_regions(s, s.selection); });
  same_line_if_fits(button_width("Pin region"));
  if (s.selection.empty()) ImGui::BeginDisabled();
  const bool pin = ImGui::Button("Pin region");
  if (s.selection.empty()) ImGui::EndDisabled();
  remember(s, "portrait/pin");
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("Pin every point of the selected points' regions where it is, so later drags leave a finished "
                      "region alone (Release region releases them)");
  if (pin) guarded(s, [&] { pin_regions(s, s.selection); });

  draw_photo_controls(s);
  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  ImVec2 size = ImGui::GetContentRegionAvail();
  size.x = std::max(size.x, 50.0f);
  size.y = std::max(size.y, 50.0f);
  const Rect canvas{p0.x, p0.y, size.x, size.y};
  s.view = fit_view(s, canvas);
  ImGui::InvisibleButton("##canvas", size);
  remember(s, "portrait/canvas");
  const bool hovered = ImGui::IsItemHovered();
  const Eigen::Vector2d mouse(io.MousePos.x, io.MousePos.y);
  // In the photo's Landmarks mode the canvas drags the photo's landmarks, not portrait points.
  const bool photo_input = photo_canvas_input(s, hovered, ImGui::IsItemActivated(), ImGui::IsItemActive(),
                                              ImGui::IsItemDeactivated());

  if (ImGui::BeginDragDropTarget()) {
    if (const ImGuiPayload* p = ImGui::AcceptDragDropPayload("MIEN_COMPONENT")) {
      const int* cj = static_cast<const int*>(p->Data);
      guarded(s, [&] { place_component(s, cj[0], cj[1]); });
    }
    ImGui::EndDragDropTarget();
  }

  if (!photo_input && ImGui::IsItemActivated()) {
    const int hit = pick_point(s, mouse.x(), mouse.y());
    s.drag = Drag{};
    s.drag.start_px = s.drag.current_px = mouse;
    if (hit >= 0) {
      if (io.KeyShift && contains(s.selection, hit)) {
        std::vector<int> sel = s.selection;
        sel.erase(std::find(sel.begin(), sel.end(), hit));
        set_selection(s, sel);
      } else {
        if (io.KeyShift) {
          std::vector<int> sel = s.selection;
          sel.push_back(hit);
          set_selection(s, sel);
        } else if (!contains(s.selection, hit)) {
          set_selection(s, {hit});
        }
        s.drag.kind = Drag::MovePoints;
        s.drag.start_portrait = s.doc.portrait;
      }
    } else {
      if (!io.KeyShift) s.selection.clear();
      s.drag.kind = Drag::BoxSelect;
      s.drag.additive = io.KeyShift;
    }
  }
  if (!photo_input && ImGui::IsItemActive() && s.drag.kind == Drag::MovePoints && mouse != s.drag.current_px) {
    s.drag.current_px = mouse;
    const Eigen::Vector2d d = drag_on_paper(s, mouse - s.drag.start_px);
    guarded(s, [&] { move_selection(s, Eigen::Vector2d(d.x() / s.view.scale, -d.y() / s.view.scale)); });
  }
  if (!photo_input && ImGui::IsItemActive() && s.drag.kind == Drag::BoxSelect) s.drag.current_px = mouse;
  if (!photo_input && ImGui::IsItemDeactivated()) {
    if (s.drag.kind == Drag::BoxSelect) {
      std::vector<int> sel = points_in_box(s, s.drag.start_px, s.drag.current_px);
      if (s.drag.additive) sel.insert(sel.end(), s.selection.begin(), s.selection.end());
      set_selection(s, sel);
    }
    s.drag = Drag{};
  }
  s.hovered = hovered && s.drag.kind == Drag::None ? pick_point(s, mouse.x(), mouse.y()) : -1;
  if (s.hovered >= 0) {
    const auto& lp = s.db->portrait_layout.points[s.hovered];
    const bool pin = contains(s.doc.pinned, s.hovered);
    ImGui::SetTooltip("%d %s (%s)%s", s.hovered, lp.name.c_str(), lp.region.c_str(),
                      pin ? "  pinned: right-click releases it" : "");
    if (pin && ImGui::IsMouseClicked(ImGuiMouseButton_Right)) guarded(s, [&] { release_pins(s, {s.hovered}); });
  }

  // Drawing: paper, the nearest frames' portraits faintly, the portrait, the control points.
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->PushClipRect(p0, ImVec2(p0.x + size.x, p0.y + size.y), true);
  dl->AddRectFilled(p0, ImVec2(p0.x + size.x, p0.y + size.y), kPaper, 6);
  draw_photo_under(s, dl);
  auto map = [&](const Eigen::Vector2d& q) { return v2(s.view.to_screen(q.x(), q.y())); };
  // Moving: the lines through fewer points (sub-pixel apart from the whole ones), whole at rest.
  const float tol = s.drag.kind == Drag::MovePoints || timeline_moving(s) ? s.moving_stroke_tolerance : 0.0f;
  if (s.doc.toggles.show_neighbors && s.status.valid)
    for (int f : s.status.match.frames)
      guarded(s, [&] {
        draw_strokes(dl, feature_strokes(s.db->frames.portraits.row(f), s.db->portrait_layout), map, s.view.scale * 0.6,
                     kGhost, 0.8f, tol);
      });
  if (s.doc.toggles.outline && !s.poser->faces().empty() && kit_topology(s, 0)) {
    // The outline costs tens of milliseconds: it follows on release, not during a drag (nor
    // during playback or a scrub of the timeline: it follows when they stop).
    if (s.outline_version != s.pose_version && s.drag.kind != Drag::MovePoints && !timeline_moving(s)) {
      guarded(s, [&] {
        static const FaceKit* kit = nullptr;
        static Eigen::MatrixXi skin;
        if (kit != s.kit) skin = skin_triangles(s.kit->neutral()), kit = s.kit;
        const auto t0 = std::chrono::steady_clock::now();
        DrawOptions opt;
        const Drawing d = draw_portrait(s.doc.portrait, s.db->portrait_layout, s.poser->faces()[0].posed, skin, opt);
        s.outline.clear();
        for (const Stroke& st : d.strokes)
          if (st.kind != "feature") s.outline.push_back(st);
        s.status.outline_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      });
      s.outline_version = s.pose_version;
    }
    draw_strokes(dl, s.outline, map, s.view.scale, IM_COL32(70, 74, 84, 255), 0.8f, tol);
  }
  // The ghost: the posed face's own portrait, faintly, so disagreement with the user's shows.
  // Outlines only: filled shapes would cover the portrait and cost a software renderer their area.
  if (s.status.valid && s.status.own_portrait.size() == s.doc.portrait.size())
    guarded(s, [&] {
      std::vector<Stroke> ghost = feature_strokes(s.status.own_portrait, s.db->portrait_layout);
      for (Stroke& st : ghost) {
        st.filled = false;
        for (double& w : st.widths) w = std::min(w, 0.06);  // thin (cm): a hint under the ink
      }
      draw_strokes(dl, ghost, map, s.view.scale, IM_COL32(40, 130, 200, 150), 1.2f, tol);
    });
  guarded(s, [&] { draw_strokes(dl, feature_strokes(s.doc.portrait, s.db->portrait_layout), map, s.view.scale, kInk, 0.8f, tol); });
  const float r = std::clamp(static_cast<float>(s.view.scale * 0.09), 3.0f, 6.0f);
  // The points' discs and rings: ImGui's own segment count for their radius (0.3 px from a true
  // circle, 8–10 segments here), not 16: 71 points were a third of the portrait's triangles.
  const std::vector<int> moved = moved_points(s);  // the selection and, when symmetric, its mirror
  for (int i = 0; i < s.db->num_points(); ++i) {
    const ImVec2 p = v2(point_on_screen(s, i));
    if (!contains(s.selection, i) && contains(moved, i)) {
      dl->AddCircleFilled(p, r + 0.5f, IM_COL32(255, 214, 160, 255), 0);
      dl->AddCircle(p, r + 0.5f, kSelected, 0, 1.6f);
    } else if (contains(s.selection, i)) {
      dl->AddCircleFilled(p, r + 1.5f, kSelected, 0);
      dl->AddCircle(p, r + 1.5f, IM_COL32(120, 60, 0, 255), 0, 1.2f);
    } else if (contains(s.doc.pinned, i)) {  // pinned: solid, where a free point is hollow
      dl->AddCircleFilled(p, r + 0.5f, kPoint, 0);
      dl->AddCircle(p, r + 0.5f, IM_COL32(20, 40, 90, 255), 0, 1.2f);
    } else {
      dl->AddCircleFilled(p, r, IM_COL32(255, 255, 255, 230), 0);
      dl->AddCircle(p, r, kPoint, 0, 1.6f);
    }
    if (contains(s.doc.pinned, i))  // and a dark centre, selected or not
      dl->AddCircleFilled(p, std::max(1.5f, r * 0.4f), IM_COL32(30, 32, 40, 255), 10);
    if (i == s.hovered) dl->AddCircle(p, r + 4, kHover, 20, 2.0f);
  }
  if (s.drag.kind == Drag::BoxSelect) {
    const ImVec2 a = v2(s.drag.start_px), b = v2(s.drag.current_px);
    dl->AddRectFilled(a, b, IM_COL32(52, 110, 200, 40));
    dl->AddRect(a, b, kPoint, 0, 0, 1.5f);
  }
  // The canvas's caption: its parts joined on one line while they fit, else on more lines
  // (bottom up), so a narrow panel cuts none of it off.
  std::vector<std::string> parts = {std::to_string(s.selection.size()) + " selected, " +
                                    std::to_string(s.doc.pinned.size()) + " pinned"};
  if (s.doc.toggles.propagation && have_prop)
    parts.push_back("propagation: " + scope_name(s.doc.toggles.propagation_scope) +
                    (s.doc.toggles.propagation_similar ? ", similar faces" : ""));
  if (s.doc.toggles.symmetric) parts.push_back("symmetric");
  std::vector<std::string> lines = {parts[0]};
  for (size_t i = 1; i < parts.size(); ++i) {
    const std::string joined = lines.back() + "  |  " + parts[i];
    if (ImGui::CalcTextSize(joined.c_str()).x <= size.x - 20) lines.back() = joined;
    else lines.push_back(parts[i]);
  }
  const float line_h = ImGui::GetTextLineHeight();
  float caption_w = 0;
  for (const std::string& l : lines) caption_w = std::max(caption_w, ImGui::CalcTextSize(l.c_str()).x);
  const Rect caption{p0.x + 10, p0.y + size.y - 8 - line_h * static_cast<float>(lines.size()), caption_w,
                     line_h * static_cast<float>(lines.size())};
  s.widgets["portrait/caption"] = caption;
  // On paper of its own: over a reference photo the grey text was lost in the picture.
  const Rect back{caption.x - 4, caption.y - 3, caption.w + 8, caption.h + 6};
  s.widgets["portrait/caption_back"] = back;
  dl->AddRectFilled(ImVec2(back.x, back.y), ImVec2(back.x + back.w, back.y + back.h), IM_COL32(246, 243, 236, 225), 4);
  for (size_t i = 0; i < lines.size(); ++i)
    dl->AddText(ImVec2(caption.x, caption.y + line_h * static_cast<float>(i)), IM_COL32(90, 90, 100, 255),
                lines[i].c_str());
  if (s.status.valid && s.status.match.far)
    dl->AddRect(p0, ImVec2(p0.x + size.x, p0.y + size.y), IM_COL32(230, 120, 30, 255), 6, 0, 3);
  dl->PopClipRect();
}

void draw_faces_panel(AppState& s) {
  const ImGuiIO& io = ImGui::GetIO();
  if (ImGui::Button("Add face"))
    ImGui::OpenPopup("##addface");
  remember(s, "faces/add");
  if (ImGui::BeginPopup("##addface")) {
    if (ImGui::IsKeyPressed(kKeyEscape, false)) ImGui::CloseCurrentPopup();  // ImGui 1.86 does not itself
    for (const FaceSpec& f : identity_presets(*s.kit))
      if (ImGui::MenuItem(f.name.c_str())) guarded(s, [&] { add_face(s, f); });
    ImGui::Separator();
    if (ImGui::MenuItem("Random identity")) guarded(s, [&] { add_face(s, random_face(s)); });
    ImGui::EndPopup();
  }
  // Each item continues the row only when it fits, so nothing is cut off in a narrow panel.
  Toggles t = s.doc.toggles;
  same_line_if_fits(ImGui::CalcTextSize("Wireframe").x + ImGui::GetFrameHeight() + 8);
  ImGui::Checkbox("Wireframe", &t.wireframe);
  remember(s, "faces/wireframe");
  same_line_if_fits(ImGui::CalcTextSize("Markers").x + ImGui::GetFrameHeight() + 8);
  ImGui::Checkbox("Markers", &t.show_markers);
  remember(s, "faces/markers");
  same_line_if_fits(140);
  int def = t.marker_deformer ? 1 : 0;
  ImGui::SetNextItemWidth(140);
  ImGui::Combo("##deformer", &def, "Blendshapes\0Markers (paper)\0");
  remember(s, "faces/deformer");
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("Blendshapes: the blended source weights on each face's identity.\n"
                      "Markers: the paper's feature-point deformation driven by the blended markers.");
  t.marker_deformer = def == 1;
  same_line_if_fits(140);
  int sol = t.paper_solver ? 1 : 0;
  ImGui::SetNextItemWidth(140);
  ImGui::Combo("##solver", &sol, "Refine solver\0Paper (K=3 blend)\0");
  remember(s, "faces/solver");
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("Refine: blendshape weights fitted to the whole portrait, pulled toward the\n"
                      "nearest frames (52%% lower error held out, docs/ACCURACY.md).\n"
                      "Paper: the inverse-distance blend of the K=3 nearest frames.");
  t.paper_solver = sol == 1;
  if (!(t == s.doc.toggles)) guarded(s, [&] { set_toggles(s, t); });
  same_line_if_fits(ImGui::CalcTextSize("Frame").x + 2 * ImGui::GetStyle().FramePadding.x);
  if (ImGui::Button("Frame")) frame_all(s);
  remember(s, "faces/frame");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Frame all (F)");
  same_line_if_fits(ImGui::CalcTextSize("Front").x + 2 * ImGui::GetStyle().FramePadding.x);
  if (ImGui::Button("Front")) front_view(s);
  remember(s, "faces/front");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Front view: look at the faces straight on, framed (Home)");

  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  ImVec2 size = ImGui::GetContentRegionAvail();
  size.x = std::max(size.x, 50.0f);
  size.y = std::max(size.y, 50.0f);
  s.faces_rect = Rect{p0.x, p0.y, size.x, size.y};
  if ((!s.camera_framed || s.framed_faces != static_cast<int>(s.doc.faces.size())) && !s.poser->faces().empty())
    frame_all(s);  // another count of faces: other viewports' aspect, the heads must still fit
  ImDrawList* dl = ImGui::GetWindowDrawList();
  if (s.faces_texture)
    dl->AddImage(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(s.faces_texture)), p0,
                 ImVec2(p0.x + size.x, p0.y + size.y), ImVec2(0, 1), ImVec2(1, 0));
  else
    dl->AddRectFilled(p0, ImVec2(p0.x + size.x, p0.y + size.y), IM_COL32(40, 42, 48, 255), 6);
  ImGui::InvisibleButton("##view", size,
                         ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonMiddle |
                             ImGuiButtonFlags_MouseButtonRight);
  ImGui::SetItemAllowOverlap();
  remember(s, "faces/view");
  // The 3D view takes the mouse only through this item (hovered for the wheel, active for drags).
  // Not on the frame the drag starts: MouseDelta then holds the whole way the cursor came
  // into the view since the last frame (hundreds of pixels: the camera jumped to yaw -3.5).
  const bool landmark_drag = s.characters && s.characters->dragging >= 0;  // Landmarks mode has the mouse
  if (ImGui::IsItemActive() && !ImGui::IsItemActivated() && !landmark_drag) {
    const ImVec2 d = io.MouseDelta;
    const bool pan = ImGui::IsMouseDown(ImGuiMouseButton_Middle) || (io.KeyShift && ImGui::IsMouseDown(0));
    if (pan) {
      const Eigen::Vector3f eye = camera_eye(s.camera);
      const Eigen::Vector3f f = (s.camera.target - eye).normalized();
      const Eigen::Vector3f r = f.cross(Eigen::Vector3f(0, 1, 0)).normalized(), u = r.cross(f);
      const float k = 2 * s.camera.distance * std::tan(s.camera.fov_y / 2) / std::max(1.0f, size.y);
      s.camera.target += (-d.x * r + d.y * u) * k;
    } else if (ImGui::IsMouseDown(0) || ImGui::IsMouseDown(1)) {
      s.camera.yaw -= d.x * 0.008f;
      s.camera.pitch = std::clamp(s.camera.pitch + d.y * 0.008f, -1.45f, 1.45f);
    }
  }
  if (ImGui::IsItemHovered() && io.MouseWheel != 0)
    s.camera.distance = std::clamp(s.camera.distance * std::pow(0.88f, io.MouseWheel), 5.0f, 400.0f);
  // Per-face captions and remove buttons over the view.
  for (int i = 0; i < static_cast<int>(s.doc.faces.size()); ++i) {
    const Rect v = face_viewport(s, i);
    // The title fits between the view's left edge and its remove button, cut with "..." (the
    // whole name in a tooltip): two or three faces, or a character's file name, are narrower.
    const std::string& name = s.doc.faces[i].name;
    const float room = v.w - 10 - (s.doc.faces.size() > 1 ? 28 + 6 : 10);
    std::string title = name;
    if (ImGui::CalcTextSize(title.c_str()).x > room) {
      while (!title.empty() && ImGui::CalcTextSize((title + "...").c_str()).x > room) {
        unsigned char c;
        do c = static_cast<unsigned char>(title.back()), title.pop_back();  // a whole UTF-8 character
        while (!title.empty() && (c & 0xC0) == 0x80);
      }
      title += "...";
    }
    const ImVec2 ts = ImGui::CalcTextSize(title.c_str());
    const Rect tr{v.x + 10, v.y + 8, ts.x, ts.y};
    s.widgets["faces/title/" + std::to_string(i)] = tr;
    dl->AddText(ImVec2(tr.x, tr.y), IM_COL32(220, 222, 228, 255), title.c_str());
    if (title != name && tr.contains(io.MousePos.x, io.MousePos.y)) ImGui::SetTooltip("%s", name.c_str());
    if (i > 0) dl->AddLine(ImVec2(v.x, v.y + 6), ImVec2(v.x, v.y + v.h - 6), IM_COL32(70, 72, 80, 255));
    if (s.doc.faces.size() > 1) {
      ImGui::SetCursorScreenPos(ImVec2(v.x + v.w - 28, v.y + 6));
      ImGui::PushID(i);
      if (ImGui::SmallButton(" x ")) {
        guarded(s, [&] { remove_face(s, i); });
        ImGui::PopID();
        break;
      }
      remember(s, "faces/remove/" + std::to_string(i));
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("Remove %s", s.doc.faces[i].name.c_str());
      ImGui::PopID();
    }
  }
  // The camera's keys, bottom left; not while a fit's progress box sits there (draw_jobs), where
  // the two overlapped and the hint's text showed through the box.
  if (!character_jobs_running(s)) {
    const char* help = "drag: orbit   shift/middle drag: pan   wheel: zoom   F: frame";
    const ImVec2 ts = ImGui::CalcTextSize(help);
    const ImVec2 at(p0.x + 8, p0.y + size.y - ts.y - 10);
    dl->AddRectFilled(ImVec2(at.x - 4, at.y - 3), ImVec2(at.x + ts.x + 4, at.y + ts.y + 3), IM_COL32(20, 22, 26, 170), 4);
    dl->AddText(at, IM_COL32(170, 172, 180, 255), help);
    s.widgets["faces/help"] = Rect{at.x - 4, at.y - 3, ts.x + 8, ts.y + 6};
  }
}

namespace {

// One piece of the status line's first part (timings, frames, distances); it wraps between pieces.
struct StatusItem {
  std::string text, tooltip, id;
};

// The longest notice shown (its end kept: a path's file name matters most).
constexpr size_t kNoticeChars = 60;

// `worst`: every number at its widest, for the height the panels leave the line (fixed, so
// the portrait never changes scale or moves when the text does).
std::vector<StatusItem> status_items(const AppState& s, bool worst = false) {
  std::vector<StatusItem> out;
  Status st = s.status;
  if (worst) {
    st.frame_ms = st.render_ms = 9999.9;
    st.query_ms = st.update_ms = 999.99;
    st.match.distance_to_data = 99.99;
    st.own_distance_mm = 99.99;
    st.match.frames.assign(3, 0);
    st.match.weights.assign(3, 1.0);
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "frame %.1f ms (render %.1f)", st.frame_ms, st.render_ms);
  out.push_back({buf, "the last frame that re-posed or re-rendered the faces, input to swap; render: its 3D view, UI pixels and swap.", ""});
  std::snprintf(buf, sizeof buf, "|  query %.2f ms  |  update %.2f ms", st.query_ms, st.update_ms);
  out.push_back({buf, "query: the solve; update: the solve and deforming every face.", ""});
  std::string frames = "|  K=" + std::to_string(st.match.frames.size()) + ":";
  size_t longest = 0;
  for (const auto& n : s.db->frames.take_names) longest = std::max(longest, n.size());
  for (size_t k = 0; k < st.match.frames.size(); ++k) {
    const int r = st.match.frames[k];
    if (worst) {
      frames.append(" ").append(longest, 'w').append("#99999 100%");  // (not " " + string: GCC 12's false -Wrestrict)
      continue;
    }
    std::snprintf(buf, sizeof buf, " %s#%d %.0f%%", s.db->frames.take_names[s.db->frames.take[r]].c_str(),
                  s.db->frames.frame[r], 100 * st.match.weights[k]);
    frames += buf;
  }
  out.push_back({frames, "the nearest database frames (take#frame) and their blend weights", ""});
  std::snprintf(buf, sizeof buf, "|  %.2f cm from data", st.match.distance_to_data);
  out.push_back({buf, "largest distance of a portrait point to the nearest frame's", ""});
  std::snprintf(buf, sizeof buf, "|  ghost %.2f mm off", st.own_distance_mm);
  out.push_back({buf, "mean distance between your portrait and the posed face's own portrait (the blue ghost)", "status/ghost"});
  return out;
}

std::string join_message(const std::string& w, const std::string& notice) {
  return w.empty() ? notice : notice.empty() ? w : w + "  |  " + notice;
}

// The worst case of the second part: the longer far warning and kNoticeChars wide letters. Its
// wrapped height is what the line reserves for the second part.
std::string worst_status_message(const AppState& s) {
  const std::string a = far_warning_text(s.db->far_distance, true), b = far_warning_text(s.db->far_distance, false);
  return join_message(a.size() > b.size() ? a : b, std::string(kNoticeChars, 'w'));
}

float wrapped_height(const std::string& text, float width) {
  return ImGui::CalcTextSize(text.c_str(), nullptr, false, width).y;
}

}  // namespace

// The second part, a row of its own that wraps: the far warning (while it is true) and the notice
// (while it shows, shown_notice), whole when it fits in the rows reserved for it at this width,
// else cut from the left (its end kept).
std::string status_message(const AppState& s, float width) {
  const std::string w = far_warning(s), notice = shown_notice(s);
  const std::string whole = join_message(w, notice);
  const float room = wrapped_height(worst_status_message(s), width);
  if (notice.size() <= kNoticeChars || wrapped_height(whole, width) <= room) return whole;
  // The longest end of the notice that still fits (binary search on the characters kept).
  size_t lo = kNoticeChars - 3, hi = notice.size();  // lo fits: the worst case reserved it
  while (lo < hi) {
    const size_t mid = (lo + hi + 1) / 2;
    if (wrapped_height(join_message(w, "..." + notice.substr(notice.size() - mid)), width) <= room) lo = mid;
    else hi = mid - 1;
  }
  return join_message(w, "..." + notice.substr(notice.size() - lo));
}

namespace {

// Rows of the first part at a width: each item's row index, and its height (pixels).
float status_layout(const std::vector<StatusItem>& items, float width, std::vector<int>* rows = nullptr) {
  const float gap = ImGui::GetStyle().ItemSpacing.x, vgap = ImGui::GetStyle().ItemSpacing.y;
  float x = 0, h = ImGui::GetTextLineHeight();
  int row = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    const float w = ImGui::CalcTextSize(items[i].text.c_str()).x;
    if (i > 0 && x + gap + w > width) {
      ++row;
      h += vgap + ImGui::GetTextLineHeight();
      x = w;
    } else {
      x += (i > 0 ? gap : 0) + w;
    }
    if (rows) rows->push_back(row);
  }
  return h;
}

}  // namespace

float status_line_height(const AppState& s, float width) {
  return status_layout(status_items(s, true), width) + ImGui::GetStyle().ItemSpacing.y +
         wrapped_height(worst_status_message(s), width);
}

void draw_status_line(AppState& s) {
  {  // the whole status area (its numbers change every frame: the e2e pixel checks leave it out)
    const ImVec2 a = ImGui::GetCursorScreenPos(), d = ImGui::GetIO().DisplaySize;
    s.widgets["status/line"] = Rect{a.x, a.y, d.x - a.x, d.y - a.y};
  }
  ImGui::Separator();
  const Status& st = s.status;
  if (!st.valid) {
    ImGui::TextDisabled("no query yet");
    return;
  }
  const std::vector<StatusItem> items = status_items(s);
  const float width = ImGui::GetContentRegionAvail().x;
  std::vector<int> rows;
  status_layout(items, width, &rows);
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0 && rows[i] == rows[i - 1]) ImGui::SameLine();
    ImGui::TextUnformatted(items[i].text.c_str());
    if (!items[i].id.empty()) remember(s, items[i].id);
    if (!items[i].tooltip.empty() && ImGui::IsItemHovered()) ImGui::SetTooltip("%s", items[i].tooltip.c_str());
  }
  // Its own row, wrapped: never cut off beside several faces' figures.
  if (const std::string m = status_message(s, width); !m.empty()) {
    const bool far = !far_warning(s).empty();
    ImGui::PushStyleColor(ImGuiCol_Text, far ? ImVec4(1.0f, 0.55f, 0.15f, 1) : ImVec4(0.55f, 0.56f, 0.6f, 1));
    ImGui::PushTextWrapPos(ImGui::GetCursorPosX() + width);
    ImGui::TextUnformatted(m.c_str());
    ImGui::PopTextWrapPos();
    ImGui::PopStyleColor();
    remember(s, far ? "status/far" : "status/notice");
  }
}

}  // namespace mien::studio
