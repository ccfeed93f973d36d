// The timeline strip under the faces and the Export animation dialog (Dear ImGui).
#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app_state.h"
#include "mien/anim/export.h"
#include "mien/facekit/facekit.h"
#include "mien/io/path.h"
#include "panels.h"
#include "timeline.h"

namespace mien::studio {

std::string export_summary(const Animation& a) {
  if (a.keys.size() == 1) return "1 key: one pose, no animation";
  char b[96];
  std::snprintf(b, sizeof b, "%zu keys, %.0f fps, %.2f s", a.keys.size(), a.fps, a.keys.empty() ? 0.0 : a.keys.back().time);
  return b;
}

std::string exported_animation_notice(const std::vector<std::string>& files) {
  // "and 1 more" left the user to guess the other faces' file names.
  std::string out = "exported the animation: ";
  for (size_t i = 0; i < files.size(); ++i)
    out.append(i ? ", " : "").append(i ? std::filesystem::path(files[i]).filename().string() : files[i]);
  return out;
}

namespace {

// GLFW key codes, as the backend stores them in io.KeysDown (letters are ASCII).
constexpr int kKeySpace = 32, kKeyK = 'K', kKeyC = 'C', kKeyV = 'V', kKeyE = 'E', kKeyDelete = 261,
              kKeyBackspace = 259, kKeyRight = 262, kKeyLeft = 263, kKeyEscape = 256;

const ImU32 kTrack = IM_COL32(30, 32, 37, 255);
const ImU32 kTick = IM_COL32(80, 84, 96, 255);
const ImU32 kTickText = IM_COL32(140, 144, 156, 255);
const ImU32 kKeyFill = IM_COL32(225, 228, 235, 255);
const ImU32 kKeyEdge = IM_COL32(20, 22, 26, 255);
const ImU32 kKeySelected = IM_COL32(255, 138, 0, 255);
const ImU32 kPlayhead = IM_COL32(255, 160, 40, 255);
const ImU32 kCurve = IM_COL32(95, 150, 220, 255);

constexpr float kTrackHeight = 46, kDiamond = 6.5f;

void remember(AppState& s, const std::string& name) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  s.widgets[name] = Rect{a.x, a.y, b.x - a.x, b.y - a.y};
}

// Pixels ↔ seconds on the track.
struct TrackMap {
  float x0 = 0, w = 1;
  double end = 4;
  float x(double t) const { return x0 + static_cast<float>(t / end) * w; }
  double t(float px) const { return std::clamp((px - x0) / w, 0.0f, 1.0f) * end; }
};

// The weight that moves most over the keys, sampled along the lane so the interpolation shows
// as it plays (eases, ramps, holds). Recomputed only when the keys change.
struct LaneCurve {
  std::vector<Key> keys;
  double fps = 0;
  int weight = -1;       ///< -1: nothing moves.
  double rate = 0;       ///< samples per second.
  Eigen::VectorXd values;
  double lo = 0, hi = 1;
};

const LaneCurve& lane_curve(const Animation& a) {
  static LaneCurve c;
  if (c.fps == a.fps && c.keys == a.keys) return c;
  c = LaneCurve{};
  c.keys = a.keys;
  c.fps = a.fps;
  if (a.keys.size() < 2) return c;
  try {
    // At most 4000 samples: a long timeline is drawn a pixel at a time anyway.
    c.rate = std::min(a.fps, 4000.0 / std::max(1e-9, a.keys.back().time));
    const Eigen::MatrixXd W = sample(a.keys, c.rate);
    const Eigen::RowVectorXd range = W.colwise().maxCoeff() - W.colwise().minCoeff();
    Eigen::Index d = 0;
    if (range.maxCoeff(&d) < 1e-6) return c;
    c.weight = static_cast<int>(d);
    c.values = W.col(d);
    c.lo = c.values.minCoeff(), c.hi = c.values.maxCoeff();
  } catch (const std::exception&) {  // keys that do not sample: no curve
    c.weight = -1;
  }
  return c;
}

int key_under(const AppState& s, const TrackMap& m, float px, float py, float cy) {
  if (std::abs(py - cy) > kDiamond + 4) return -1;
  int best = -1;
  float best_d = kDiamond + 3;
  const auto& keys = s.doc.animation.keys;
  for (int i = 0; i < static_cast<int>(keys.size()); ++i) {
    const float d = std::abs(m.x(keys[i].time) - px);
    if (d <= best_d) best_d = d, best = i;
  }
  return best;
}

void diamond(ImDrawList* dl, ImVec2 c, float r, ImU32 fill, ImU32 edge) {
  const ImVec2 p[4] = {{c.x, c.y - r}, {c.x + r, c.y}, {c.x, c.y + r}, {c.x - r, c.y}};
  dl->AddConvexPolyFilled(p, 4, fill);
  dl->AddPolyline(p, 4, edge, ImDrawFlags_Closed, 1.3f);
}

bool selected(const AppState& s, int i) {
  return std::binary_search(s.timeline.selected.begin(), s.timeline.selected.end(), i);
}

void select_only(AppState& s, int i) { s.timeline.selected = {i}; }

void toggle_selected(AppState& s, int i) {
  auto& sel = s.timeline.selected;
  const auto it = std::lower_bound(sel.begin(), sel.end(), i);
  if (it != sel.end() && *it == i) sel.erase(it);
  else sel.insert(it, i);
}

void jump_to_key(AppState& s, int dir) {
  const auto& keys = s.doc.animation.keys;
  const double t = s.timeline.playhead, eps = 0.25 / s.doc.animation.fps;
  if (dir > 0) {
    for (const Key& k : keys)
      if (k.time > t + eps) return seek(s, k.time);
  } else {
    for (auto it = keys.rbegin(); it != keys.rend(); ++it)
      if (it->time < t - eps) return seek(s, it->time);
  }
}

constexpr float kPlayWidth = 58, kFpsWidth = 78, kInterpWidth = 82;

}  // namespace

std::string playhead_info(const AppState& s) {
  const auto& keys = s.doc.animation.keys;
  const LaneCurve& curve = lane_curve(s.doc.animation);
  std::string curve_name;
  if (curve.weight >= 0 && curve.weight < static_cast<int>(s.db->weight_names.size())) {
    // Named as the exports (glTF targets, Live Link columns, Blender's shape keys) name it: the
    // ARKit shape this kit shape drives, not the kit's own name (mouthSmileLeft, not mouthSmile_L).
    Eigen::MatrixXd one = Eigen::MatrixXd::Zero(1, static_cast<Eigen::Index>(s.db->weight_names.size()));
    one(0, curve.weight) = 1;
    const Eigen::MatrixXd a = arkit_from_ict(one, s.db->weight_names);
    Eigen::Index k = 0;
    curve_name = "  |  curve: " + (a.size() && a.row(0).maxCoeff(&k) > 0 ? arkit_camel_names()[k] : s.db->weight_names[curve.weight]);
  }
  char info[160];
  std::snprintf(info, sizeof info, "%.2f s  frame %d  |  %zu key%s%s", s.timeline.playhead,
                frame_of(s.timeline.playhead, s.doc.animation.fps), keys.size(), keys.size() == 1 ? "" : "s",
                curve_name.c_str());
  return info;
}

namespace {

// The header's items left to right (play … interpolation, then the playhead's info), pixels.
std::vector<float> header_widths(const AppState& s) {
  return {kPlayWidth,         button_width("Set key"), button_width("Delete"), checkbox_width("Auto-key"),
          checkbox_width("Loop"), kFpsWidth,           kInterpWidth,           ImGui::CalcTextSize(playhead_info(s).c_str()).x};
}

// The rows the header wraps to in `avail` pixels, by the rule same_line_if_fits applies: an
// item continues its row when it ends left of the right edge.
int header_rows(const std::vector<float>& widths, float avail) {
  const float gap = ImGui::GetStyle().ItemSpacing.x;
  int rows = 1;
  float right = 0;
  for (size_t i = 0; i < widths.size(); ++i) {
    if (i > 0 && right + gap + widths[i] < avail) right += gap + widths[i];
    else rows += i > 0, right = widths[i];
  }
  return rows;
}

void draw_controls(AppState& s) {
  TimelineUi& ui = s.timeline;
  Animation& a = s.doc.animation;
  // Each item continues the row only when it fits (timeline_height gave the rows it wraps to),
  // so a narrow window cuts nothing off.
  const std::vector<float> w = header_widths(s);
  if (ImGui::Button(ui.playing ? "Pause" : "Play", ImVec2(kPlayWidth, 0))) guarded(s, [&] { toggle_playback(s); });
  remember(s, "timeline/play");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Play / pause (Space)");
  same_line_if_fits(w[1]);
  if (ImGui::Button("Set key")) guarded(s, [&] { set_key(s); });
  remember(s, "timeline/setkey");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Key the current pose (portrait, pins, weights) at the playhead (K)");
  same_line_if_fits(w[2]);
  const bool any = !ui.selected.empty();
  if (!any) ImGui::BeginDisabled();
  if (ImGui::Button("Delete")) guarded(s, [&] { delete_keys(s, ui.selected); });
  if (!any) ImGui::EndDisabled();
  remember(s, "timeline/delete");
  same_line_if_fits(w[3]);
  ImGui::Checkbox("Auto-key", &ui.auto_key);
  remember(s, "timeline/autokey");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Every edit of the pose keys itself at the playhead");
  same_line_if_fits(w[4]);
  ImGui::Checkbox("Loop", &ui.loop);
  remember(s, "timeline/loop");
  same_line_if_fits(w[5]);
  int rate = static_cast<int>(std::find(std::begin(kTimelineRates), std::end(kTimelineRates), a.fps) - std::begin(kTimelineRates));
  ImGui::SetNextItemWidth(kFpsWidth);
  if (ImGui::Combo("##fps", &rate, "24 fps\0" "30 fps\0" "60 fps\0") && rate >= 0 && rate < 3)
    guarded(s, [&] { set_fps(s, kTimelineRates[rate]); });
  remember(s, "timeline/fps");
  same_line_if_fits(w[6]);
  // The interpolation of the selected keys (the segment after each).
  int mode = any && ui.selected[0] < static_cast<int>(a.keys.size()) ? static_cast<int>(a.keys[ui.selected[0]].interp) : 0;
  if (!any) ImGui::BeginDisabled();
  ImGui::SetNextItemWidth(kInterpWidth);
  if (ImGui::Combo("##interp", &mode, "cubic\0" "linear\0" "step\0"))
    guarded(s, [&] { set_interp(s, ui.selected, static_cast<Interp>(mode)); });
  if (!any) ImGui::EndDisabled();
  remember(s, "timeline/interp");
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("How the weights travel from the selected keys to the next: cubic (monotone, never\n"
                      "overshoots a key), linear, or step (hold until the next key)");
  // The playhead's info in the header, at its row's right end: over the ruler it hid its ticks.
  const float right = ImGui::GetItemRectMax().x + ImGui::GetStyle().ItemSpacing.x + w[7];
  const float edge = ImGui::GetWindowPos().x + ImGui::GetWindowContentRegionMax().x;
  if (right < edge) {
    ImGui::SameLine();
    ImGui::SetCursorScreenPos(ImVec2(edge - w[7], ImGui::GetCursorScreenPos().y));
  }
  ImGui::AlignTextToFramePadding();
  ImGui::TextUnformatted(playhead_info(s).c_str());
  remember(s, "timeline/info");
}

void draw_track(AppState& s) {
  TimelineUi& ui = s.timeline;
  const ImGuiIO& io = ImGui::GetIO();
  const auto& keys = s.doc.animation.keys;
  const double fps = s.doc.animation.fps;
  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  const float w = std::max(60.0f, ImGui::GetContentRegionAvail().x);
  const float pad = 10;  // the diamonds at 0 and at the end stay whole
  TrackMap m{p0.x + pad, w - 2 * pad, view_end(s)};
  ImGui::InvisibleButton("##track", ImVec2(w, kTrackHeight), ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight);
  remember(s, "timeline/track");
  s.widgets["timeline/lane"] = Rect{m.x0, p0.y, m.w, kTrackHeight};  // t = fx · view_end
  const float cy = p0.y + kTrackHeight - 15;
  const float mx = io.MousePos.x, my = io.MousePos.y;

  if (ImGui::IsItemActivated() && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
    const int hit = key_under(s, m, mx, my, cy);
    if (hit >= 0) {
      if (io.KeyShift) toggle_selected(s, hit);
      else if (!selected(s, hit)) select_only(s, hit);
      ui.dragging_keys = selected(s, hit);
      ui.drag_edited = false;
      ui.drag_start_x = mx;
      ui.drag_keys = keys;
      ui.drag_selected = ui.selected;
    } else {
      if (!io.KeyShift) ui.selected.clear();
      ui.scrubbing = true;
      ui.playing = false;
      guarded(s, [&] { seek(s, m.t(mx)); });
    }
  }
  if (ImGui::IsItemActive() && ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
    if (ui.dragging_keys) guarded(s, [&] { drag_selected_keys(s, (mx - ui.drag_start_x) / m.w * m.end); });
    else if (ui.scrubbing) guarded(s, [&] { seek(s, m.t(mx)); });
  }
  if (ImGui::IsItemDeactivated()) {
    if (ui.dragging_keys && ui.drag_edited) guarded(s, [&] { show_frame(s, true); });
    ui.dragging_keys = ui.scrubbing = false;
    ui.drag_keys.clear();
  }
  if (ImGui::IsItemHovered() && ImGui::IsMouseClicked(ImGuiMouseButton_Right)) {
    const int hit = key_under(s, m, mx, my, cy);
    if (hit >= 0) {
      if (!selected(s, hit)) select_only(s, hit);
      ImGui::OpenPopup("##keymenu");
    }
  }
  if (ImGui::BeginPopup("##keymenu")) {
    const std::vector<int> sel = ui.selected;
    for (Interp mode : {Interp::Cubic, Interp::Linear, Interp::Step}) {
      const bool on = !sel.empty() && sel[0] < static_cast<int>(keys.size()) && keys[sel[0]].interp == mode;
      if (ImGui::MenuItem(interp_name(mode), nullptr, on)) guarded(s, [&] { set_interp(s, sel, mode); });
    }
    ImGui::Separator();
    if (ImGui::MenuItem("Copy", "Ctrl+C")) copy_keys(s);
    if (ImGui::MenuItem("Delete", "Del")) guarded(s, [&] { delete_keys(s, sel); });
    ImGui::EndPopup();
  }

  // Drawing: the lane, a ruler (seconds, and frames when there is room), the curve of the
  // weight that moves most, the keys, the playhead.
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const LaneCurve& curve = lane_curve(s.doc.animation);
  dl->PushClipRect(p0, ImVec2(p0.x + w, p0.y + kTrackHeight), true);
  dl->AddRectFilled(p0, ImVec2(p0.x + w, p0.y + kTrackHeight), kTrack, 4);
  const float px_per_frame = m.w / static_cast<float>(m.end * fps);
  const int step = px_per_frame >= 6 ? 1 : px_per_frame >= 1.2f ? 5 : static_cast<int>(fps);
  const int frames = static_cast<int>(std::lround(m.end * fps));
  for (int f = 0; f <= frames; f += step) {
    const float x = m.x(f / fps);
    const bool second = f % static_cast<int>(fps) == 0;
    dl->AddLine(ImVec2(x, p0.y + (second ? 2.0f : 9.0f)), ImVec2(x, p0.y + 14), kTick, second ? 1.4f : 1.0f);
    if (second) {
      char label[16];
      std::snprintf(label, sizeof label, "%ds", static_cast<int>(std::lround(f / fps)));
      if (x + 3 + ImGui::CalcTextSize(label).x < p0.x + w) dl->AddText(ImVec2(x + 3, p0.y + 1), kTickText, label);
    }
  }
  dl->AddLine(ImVec2(m.x0, cy), ImVec2(m.x0 + m.w, cy), kTick, 1.0f);
  if (curve.weight >= 0) {
    std::vector<ImVec2> pts;
    const float amp = 9;
    const double span = curve.hi - curve.lo;
    for (float px = 0; px <= m.w + 0.5f; px += 2) {
      const double t = m.t(m.x0 + px);
      const Eigen::Index f = std::clamp<Eigen::Index>(std::lround(t * curve.rate), 0, curve.values.size() - 1);
      const double v = (curve.values(f) - curve.lo) / span;
      pts.push_back(ImVec2(m.x0 + px, cy + amp - 2 * amp * static_cast<float>(v)));
    }
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), kCurve, ImDrawFlags_None, 1.8f);
  }
  for (int i = 0; i < static_cast<int>(keys.size()); ++i) {
    const ImVec2 c(m.x(keys[i].time), cy);
    const bool sel = selected(s, i);
    diamond(dl, c, sel ? kDiamond + 1 : kDiamond, sel ? kKeySelected : kKeyFill, kKeyEdge);
    s.widgets["timeline/key/" + std::to_string(i)] = Rect{c.x - kDiamond, c.y - kDiamond, 2 * kDiamond, 2 * kDiamond};
  }
  const float hx = m.x(ui.playhead);
  dl->AddLine(ImVec2(hx, p0.y), ImVec2(hx, p0.y + kTrackHeight), kPlayhead, 2.0f);
  const ImVec2 tri[3] = {{hx - 5, p0.y}, {hx + 5, p0.y}, {hx, p0.y + 7}};
  dl->AddConvexPolyFilled(tri, 3, kPlayhead);
  if (keys.empty()) {
    const char* hint = "no keys: pose the face, then Set key (K); Space plays";
    dl->AddText(ImVec2(m.x0 + 40, cy - 8), kTickText, hint);
  }
  dl->PopClipRect();
}

}  // namespace

float timeline_height(const AppState& s, float width) {
  return kTrackHeight + header_rows(header_widths(s), width) * ImGui::GetFrameHeightWithSpacing() +
         2 * ImGui::GetStyle().ItemSpacing.y;
}

void draw_timeline(AppState& s) {
  guarded(s, [&] {
    timeline_after_edits(s);
    tick_playback(s, ImGui::GetIO().DeltaTime);
  });
  s.animating = s.timeline.playing;
  draw_controls(s);
  draw_track(s);
}

void handle_timeline_shortcuts(AppState& s) {
  const ImGuiIO& io = ImGui::GetIO();
  if (io.WantTextInput || ImGui::IsPopupOpen(nullptr, ImGuiPopupFlags_AnyPopupId)) return;
  TimelineUi& ui = s.timeline;
  const double frame = 1.0 / s.doc.animation.fps;
  guarded(s, [&] {
    if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyC, false)) {
      const int n = copy_keys(s);
      if (n) notify(s, "copied " + std::to_string(n) + " key" + (n == 1 ? "" : "s"));
    } else if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyV, false)) {
      paste_keys(s);
    } else if (io.KeyCtrl && ImGui::IsKeyPressed(kKeyE, false)) {
      ui.export_open = true;
    } else if (io.KeyCtrl) {
      return;  // the studio's own Ctrl shortcuts
    } else if (ImGui::IsKeyPressed(kKeyK, false)) {
      set_key(s);
    } else if (ImGui::IsKeyPressed(kKeySpace, false)) {
      toggle_playback(s);
    } else if (ImGui::IsKeyPressed(kKeyDelete, false) || ImGui::IsKeyPressed(kKeyBackspace, false)) {
      delete_keys(s, ui.selected);
    } else if (ImGui::IsKeyPressed(kKeyRight)) {
      ui.playing = false;
      io.KeyShift ? jump_to_key(s, +1) : seek(s, ui.playhead + frame);
    } else if (ImGui::IsKeyPressed(kKeyLeft)) {
      ui.playing = false;
      io.KeyShift ? jump_to_key(s, -1) : seek(s, ui.playhead - frame);
    }
  });
}

void draw_export_animation_dialog(AppState& s) {
  TimelineUi& ui = s.timeline;
  const char* title = "Export animation";
  if (ui.export_open) {
    ui.export_open = false;
    if (ui.export_path.empty()) ui.export_path = (s.export_dir.empty() ? std::string("export") : s.export_dir) + "/animation.glb";
    ui.export_faces.assign(s.doc.faces.size(), 1);
    ImGui::OpenPopup(title);
  }
  if (ui.export_faces.size() != s.doc.faces.size()) ui.export_faces.assign(s.doc.faces.size(), 1);
  ImGui::SetNextWindowSize(ImVec2(560, 0), ImGuiCond_Appearing);
  if (!ImGui::BeginPopupModal(title, nullptr, ImGuiWindowFlags_NoSavedSettings)) return;
  const bool csv = has_extension(ui.export_path, ".csv");
  ImGui::TextUnformatted("File: .glb (each face with 52 ARKit morph targets and their animation) or");
  ImGui::TextUnformatted(".csv (Live Link Face, the weights only):");
  ImGui::SetNextItemWidth(-1);
  if (ImGui::IsWindowAppearing()) ImGui::SetKeyboardFocusHere();
  const bool enter = ImGui::InputText("##animpath", &ui.export_path,
                                      ImGuiInputTextFlags_EnterReturnsTrue | ImGuiInputTextFlags_AutoSelectAll);
  ImGui::TextUnformatted(export_summary(s.doc.animation).c_str());
  if (!csv) {
    ImGui::TextUnformatted("Faces:");
    for (size_t i = 0; i < s.doc.faces.size(); ++i) {
      bool on = ui.export_faces[i];
      ImGui::SameLine();
      ImGui::PushID(static_cast<int>(i));
      if (ImGui::Checkbox(s.doc.faces[i].name.c_str(), &on)) ui.export_faces[i] = on;
      ImGui::PopID();
    }
    // Which file each face goes to, before it is written (the first at the path, the others beside it).
    std::vector<int> faces;
    for (size_t i = 0; i < ui.export_faces.size(); ++i)
      if (ui.export_faces[i]) faces.push_back(static_cast<int>(i));
    if (faces.size() > 1) {
      std::string names = "One file per face:";
      for (const std::string& f : animation_files(s, ui.export_path, faces))
        names.append(" ").append(std::filesystem::path(f).filename().string());
      ImGui::TextWrapped("%s", names.c_str());
    }
  }
  if (ImGui::Button("Export", ImVec2(120, 0)) || enter) {
    guarded(s, [&] {
      std::vector<int> faces;
      for (size_t i = 0; i < ui.export_faces.size(); ++i)
        if (ui.export_faces[i]) faces.push_back(static_cast<int>(i));
      const auto files = export_animation(s, ui.export_path, faces);
      notify(s, exported_animation_notice(files));
    });
    ImGui::CloseCurrentPopup();
  }
  ImGui::SameLine();
  if (ImGui::Button("Cancel", ImVec2(120, 0)) || ImGui::IsKeyPressed(kKeyEscape)) ImGui::CloseCurrentPopup();
  ImGui::EndPopup();
}

}  // namespace mien::studio
