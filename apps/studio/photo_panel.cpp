#include "photo_panel.h"

#include <imgui.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "app_state.h"
#include "panels.h"
#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/core/similarity.h"
#include "mien/facekit/facekit.h"
#include "mien/io/path.h"
#include "mien/landmarks/landmarks.h"
#include "mien/photo/eye_state.h"

namespace mien::studio {

// A photo being read on a worker thread: the image, dlib's detection and the fit.
struct PhotoJob {
  std::string path;
  std::atomic<bool> finished{false};
  std::optional<PhotoRef> result;  ///< set when finished without error
  std::string error;               ///< set when finished with one
  std::thread thread;
  ~PhotoJob() {
    if (thread.joinable()) thread.join();
  }
};

namespace {

// dlib's model takes seconds to load: once per process, on first use (a worker thread's or the
// UI's), behind a lock (one detection at a time; a failed load is tried again next time).
std::mutex g_detector_mu;
std::optional<FaceLandmarks> detect_face(const RgbImage& image) {
  std::lock_guard<std::mutex> lock(g_detector_mu);
  static std::unique_ptr<LandmarkDetector> d;
  if (!d) d = std::make_unique<LandmarkDetector>();
  return d->detect(image);
}

const PhotoFitter& fitter(const FaceKit& kit) {
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  static const FaceKit* for_kit = nullptr;
  static std::unique_ptr<PhotoFitter> f;
  if (!f || for_kit != &kit) {
    f = std::make_unique<PhotoFitter>(kit, read_landmark_layout(default_layout_dir() + "/landmarks68.csv", kit.num_vertices()));
    for_kit = &kit;
  }
  return *f;
}

// Fits the kit to the photo's landmarks (those the user placed trusted more) and aligns the
// photo to the default face's landmarks posed with the fitted expression (so the photo sits
// where "Fit to photo" puts the portrait).
void fit_and_align(const FaceKit& kit, PhotoRef& p) {
  const PhotoFitter& f = fitter(kit);
  PhotoFitOptions o = with_image_measures({}, p.image, p.landmarks);
  if (!p.placed.empty()) {
    o.landmark_weight = Eigen::VectorXd::Ones(68);
    for (int i : p.placed) o.landmark_weight[i] = kPlacedLandmarkWeight;
  }
  p.fit = f.fit(p.landmarks, o);
  const Eigen::MatrixXd M = f.model_points(Eigen::VectorXd::Zero(kit.num_identities()), p.fit.weights, p.fit.vertex);
  Eigen::MatrixXd q(68, 2);
  q.col(0) = p.landmarks.col(0);
  q.col(1) = -p.landmarks.col(1);
  const SimilarityTransform<2> T = umeyama<2>(q, M.leftCols(2));
  p.A = T.linear();
  p.t = T.translation;
}

// Reads the image and fits it: with `landmarks` given (a session's), dlib is not needed.
// Thread-safe (the worker's and the UI's one way to make a photo).
PhotoRef load_photo(const FaceKit& kit, const std::string& path, const Eigen::MatrixXd* landmarks = nullptr,
                    const Eigen::MatrixXd* detected = nullptr, std::vector<int> placed = {}) {
  PhotoRef p;
  p.path = std::filesystem::absolute(path).lexically_normal().string();  // a session opens it from anywhere
  p.image = read_image(path);
  if (landmarks) {
    p.landmarks = *landmarks;
    p.detected = detected ? *detected : *landmarks;
  } else {
    const auto found = detect_face(p.image);
    if (!found) throw InvalidInput(path + ": no face found");
    p.landmarks = p.detected = found->points;
    if (found->smaller_box_points.rows() > 0)  // dlib's mouth moved with its box: the reading the face fits better (photo.h)
      p.landmarks = p.detected = fit_readings(fitter(kit), p.image, found->points, found->smaller_box_points, {}).detected;
  }
  p.placed = std::move(placed);
  fit_and_align(kit, p);
  return p;
}

// Makes a loaded photo the open one (keeps the GL texture id and the opacity; bumps the version
// so the main loop uploads the new image); says so unless `what` is empty.
void install_photo(AppState& s, PhotoRef p, const std::string& what) {
  p.opacity = s.photo.opacity;
  p.version = s.photo.version + 1;
  p.texture = s.photo.texture;  // the main loop replaces its content
  s.photo = std::move(p);
  if (what.empty()) return;  // a session's photo: the session's own notice says it was opened
  notify(s, what + " " + s.photo.path + ": " + photo_fit_words(s.photo.fit.reprojection) +
            "; Fit to photo poses the portrait");
}

ImVec2 v2(const Eigen::Vector2d& q) { return ImVec2(static_cast<float>(q.x()), static_cast<float>(q.y())); }

}  // namespace

std::string photo_fit_words(double reprojection) {
  char b[64];
  std::snprintf(b, sizeof b, "landmarks off by %.1f%% of the eye span on average", 100 * reprojection);
  return b;
}

bool is_image_path(const std::string& path) {
  const std::string e = lower_extension(path);
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".bmp";
}

Eigen::Vector2d photo_to_portrait(const PhotoRef& p, const Eigen::Vector2d& px) {
  return p.A * Eigen::Vector2d(px.x(), -px.y()) + p.t;
}

Eigen::Vector2d portrait_to_photo(const PhotoRef& p, const Eigen::Vector2d& cm) {
  const Eigen::Vector2d q = p.A.inverse() * (cm - p.t);
  return {q.x(), -q.y()};
}

void open_photo(AppState& s, const std::string& path) { install_photo(s, load_photo(*s.kit, path), "photo"); }

void start_open_photo(AppState& s, const std::string& path) {
  if (photo_job_running(s)) throw InvalidInput(path + ": another photo is still being read (" + s.photo_job->path + ")");
  auto job = std::make_shared<PhotoJob>();
  job->path = path;
  PhotoJob* j = job.get();
  const FaceKit* kit = s.kit;
  j->thread = std::thread([j, kit] {
    try {
      j->result = load_photo(*kit, j->path);
    } catch (const std::exception& e) {
      j->error = e.what();
      if (j->error.find(j->path) == std::string::npos) j->error = j->path + ": " + j->error;  // one line naming the file
    }
    j->finished = true;
  });
  s.photo_job = std::move(job);
  notify(s, "finding the face in " + path + " ...", NoticeKind::Progress);
}

bool photo_job_running(const AppState& s) { return s.photo_job != nullptr; }

std::string photo_job_path(const AppState& s) { return s.photo_job ? s.photo_job->path : std::string(); }

void poll_photo_job(AppState& s) {
  if (!s.photo_job || !s.photo_job->finished) return;
  std::shared_ptr<PhotoJob> done = std::move(s.photo_job);
  done->thread.join();
  if (done->result) {
    install_photo(s, std::move(*done->result), "photo");
  } else {
    report_error(s, done->error);  // the photo before it stays
    // The status line's "finding the face in ..." is over: the failure takes its place.
    if (s.notice == "finding the face in " + done->path + " ...") notify(s, "failed: " + done->error, NoticeKind::Warning);
  }
}

void wait_photo_job(AppState& s, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (s.photo_job && !s.photo_job->finished && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  poll_photo_job(s);
}

nlohmann::json photo_session_json(const PhotoRef& p) {
  auto flat = [](const Eigen::MatrixXd& m) {
    std::vector<double> v;
    for (int i = 0; i < m.rows(); ++i) v.insert(v.end(), {m(i, 0), m(i, 1)});
    return v;
  };
  return {{"path", p.path},          {"landmarks", flat(p.landmarks)}, {"detected", flat(p.detected)},
          {"placed", p.placed},      {"opacity", p.opacity},           {"show", p.show}};
}

void open_session_photo(AppState& s, const SessionPhoto& sp) {
  PhotoRef p = load_photo(*s.kit, sp.path, &sp.landmarks, &sp.detected, sp.placed);
  s.photo.opacity = sp.opacity;
  install_photo(s, std::move(p), "");
  s.photo.show = sp.show;
}

void close_photo(AppState& s) {
  const unsigned tex = s.photo.texture;
  const std::uint64_t v = s.photo.version;
  s.photo = PhotoRef{};
  s.photo.texture = tex;
  s.photo.version = v + 1;
}

void refit_photo(AppState& s) {
  if (!s.photo.loaded()) return;
  fit_and_align(*s.kit, s.photo);
}

void release_landmark(AppState& s, int landmark) {
  PhotoRef& p = s.photo;
  const auto it = std::find(p.placed.begin(), p.placed.end(), landmark);
  if (!p.loaded() || it == p.placed.end()) return;
  p.placed.erase(it);
  p.landmarks.row(landmark) = p.detected.row(landmark);
  refit_photo(s);
  notify(s, "landmark " + std::to_string(landmark) + " back where dlib found it: refitted (" +
            photo_fit_words(p.fit.reprojection) + ")");
}

void fit_portrait_to_photo(AppState& s) {
  if (!s.photo.loaded()) throw InvalidInput("no reference photo is open (File → Open reference photo…)");
  push_undo(s);
  s.doc.portrait = s.solver->refiner().portrait_of_weights(s.photo.fit.weights);
  s.doc.pinned.clear();
  s.doc.released.clear();  // the photo's portrait: nothing of it is the user's placement
  s.selection.clear();
  requery(s);
  notify(s, "posed from the photo " + s.photo.path);
}

float opacity_fill_end(float left, float right, float opacity) {
  // Dear ImGui 1.86's slider: 2 px of padding each side and a grab of GrabMinSize, its centre
  // running over the rest (SliderBehaviorT); a float slider's grab is GrabMinSize wide.
  const float pad = 2, grab = std::min(ImGui::GetStyle().GrabMinSize, right - left - 2 * pad);
  return left + pad + grab / 2 + std::clamp(opacity, 0.0f, 1.0f) * (right - left - 2 * pad - grab);
}

void draw_photo_controls(AppState& s) {
  poll_photo_job(s);
  if (photo_job_running(s)) {
    ImGui::TextDisabled("finding the face in %s ...", std::filesystem::path(s.photo_job->path).filename().c_str());
  }
  PhotoRef& p = s.photo;
  if (!p.loaded()) return;
  ImGui::Checkbox("Photo", &p.show);
  s.widgets["photo/show"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                 ImGui::GetItemRectSize().y};
  // One row: the slider takes what the others leave it (up to 110 px), so the close button does
  // not wrap onto a row of its own and push the portrait down.
  const ImGuiStyle& st = ImGui::GetStyle();
  const float close_w = ImGui::CalcTextSize("x").x + 2 * st.FramePadding.x;
  const float others = checkbox_width("Photo") + button_width("Fit to photo") + checkbox_width("Landmarks") + close_w +
                       4 * st.ItemSpacing.x;
  // Too narrow for its label ("opacity 0" at 1024 px), it takes its full width on a wrapped row.
  const float label = ImGui::CalcTextSize("opacity 0.00").x + 2;  // its text is clipped to the frame
  float slider = std::min(ImGui::GetContentRegionAvail().x - others - 1, 110.0f);
  if (slider < label) slider = 110.0f;
  same_line_if_fits(slider);
  ImGui::SetNextItemWidth(slider);
  // No handle over the label: the value is a fill behind it, ending where the handle's centre
  // would be (where a click sets the value), the label drawn whole on top at any value.
  // Hovered or held, the frame greys lighter (ImGui's blue would hide the fill).
  ImGui::PushStyleColor(ImGuiCol_SliderGrab, ImVec4(0, 0, 0, 0));
  ImGui::PushStyleColor(ImGuiCol_SliderGrabActive, ImVec4(0, 0, 0, 0));
  ImGui::PushStyleColor(ImGuiCol_FrameBgHovered, ImVec4(0.26f, 0.27f, 0.31f, 1));
  ImGui::PushStyleColor(ImGuiCol_FrameBgActive, ImVec4(0.30f, 0.31f, 0.35f, 1));
  ImGui::SliderFloat("##opacity", &p.opacity, 0.0f, 1.0f, "", ImGuiSliderFlags_NoInput | ImGuiSliderFlags_AlwaysClamp);
  ImGui::PopStyleColor(4);
  {
    const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
    ImDrawList* dl = ImGui::GetWindowDrawList();
    dl->AddRectFilled(a, ImVec2(opacity_fill_end(a.x, b.x, p.opacity), b.y), kOpacityFill, st.FrameRounding,
                      ImDrawFlags_RoundCornersLeft);
    char text[32];
    std::snprintf(text, sizeof text, "opacity %.2f", p.opacity);
    const ImVec2 size = ImGui::CalcTextSize(text);
    dl->PushClipRect(a, b, true);
    dl->AddText(ImVec2(std::floor((a.x + b.x - size.x) / 2), std::floor((a.y + b.y - size.y) / 2)),
                ImGui::GetColorU32(ImGuiCol_Text), text);
    dl->PopClipRect();
  }
  s.widgets["photo/opacity"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                    ImGui::GetItemRectSize().y};
  if (ImGui::IsItemHovered() && !ImGui::IsItemActive()) ImGui::SetTooltip("The photo's opacity under the portrait");
  same_line_if_fits(button_width("Fit to photo"));
  if (ImGui::Button("Fit to photo")) guarded(s, [&] { fit_portrait_to_photo(s); });
  s.widgets["photo/fit"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                ImGui::GetItemRectSize().y};
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("Pose the portrait and every face with the photo's expression (%s)",
                      photo_fit_words(p.fit.reprojection).c_str());
  same_line_if_fits(checkbox_width("Landmarks"));
  ImGui::Checkbox("Landmarks", &p.edit_landmarks);
  s.widgets["photo/landmarks"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y,
                                      ImGui::GetItemRectSize().x, ImGui::GetItemRectSize().y};
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Show dlib's 68 landmarks; drag one that is misplaced and the fit is redone");
  same_line_if_fits(close_w);
  if (ImGui::SmallButton("x")) close_photo(s);
  s.widgets["photo/close"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                  ImGui::GetItemRectSize().y};
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Close the reference photo");
}

void draw_photo_under(AppState& s, ImDrawList* dl) {
  const PhotoRef& p = s.photo;
  if (!p.loaded()) return;
  auto screen = [&](double x, double y) {
    const Eigen::Vector2d cm = photo_to_portrait(p, Eigen::Vector2d(x, y));
    return v2(s.view.to_screen(cm.x(), cm.y()));
  };
  const double w = p.image.width, h = p.image.height;
  if (p.show && p.texture != 0) {
    const ImU32 tint = IM_COL32(255, 255, 255, static_cast<int>(255 * std::clamp(p.opacity, 0.0f, 1.0f)));
    dl->AddImageQuad(reinterpret_cast<ImTextureID>(static_cast<std::intptr_t>(p.texture)), screen(0, 0), screen(w, 0),
                     screen(w, h), screen(0, h), ImVec2(0, 0), ImVec2(1, 0), ImVec2(1, 1), ImVec2(0, 1), tint);
  }
  if (p.edit_landmarks)  // dlib's in green, placed ones in amber with a ring (as pins are solid)
    for (int i = 0; i < p.landmarks.rows(); ++i) {
      const ImVec2 q = screen(p.landmarks(i, 0), p.landmarks(i, 1));
      const bool placed = std::binary_search(p.placed.begin(), p.placed.end(), i);
      dl->AddCircleFilled(q, i == p.dragging ? 4.5f : 3.0f, placed ? IM_COL32(230, 160, 30, 240) : IM_COL32(40, 180, 80, 230), 12);
      if (placed) dl->AddCircle(q, 5.5f, IM_COL32(230, 160, 30, 240), 12, 1.2f);
    }
}

bool photo_canvas_input(AppState& s, bool hovered, bool activated, bool active, bool deactivated) {
  PhotoRef& p = s.photo;
  if (!p.loaded() || !p.edit_landmarks) return false;
  const ImVec2 m = ImGui::GetIO().MousePos;
  const Eigen::Vector2d cm = s.view.to_portrait(m.x, m.y);
  const Eigen::Vector2d px = portrait_to_photo(p, cm);
  if (activated) {
    p.dragging = -1;
    double best = 0;
    for (int i = 0; i < p.landmarks.rows(); ++i) {
      const Eigen::Vector2d l = p.landmarks.row(i).transpose();
      const Eigen::Vector2d on = s.view.to_screen(photo_to_portrait(p, l).x(), photo_to_portrait(p, l).y());
      const double d = (on - Eigen::Vector2d(m.x, m.y)).norm();
      if (d <= 8 && (p.dragging < 0 || d < best)) p.dragging = i, best = d;
    }
  }
  if (active && p.dragging >= 0) p.landmarks.row(p.dragging) = px.transpose();
  if (deactivated && p.dragging >= 0) {
    if (!std::binary_search(p.placed.begin(), p.placed.end(), p.dragging))
      p.placed.insert(std::upper_bound(p.placed.begin(), p.placed.end(), p.dragging), p.dragging);
    p.dragging = -1;
    // The photo's alignment follows the fit; the dragged point stays where it was dropped
    // in the photo's pixels.
    guarded(s, [&] {
      refit_photo(s);
      notify(s, "landmark moved: refitted (" + photo_fit_words(p.fit.reprojection) + ")");
    });
  }
  if (hovered && p.dragging < 0) {
    // The landmark under the mouse: a placed one is released by a right-click, as a pin is.
    int near = -1;
    for (int i = 0; i < p.landmarks.rows() && near < 0; ++i) {
      const Eigen::Vector2d l = photo_to_portrait(p, p.landmarks.row(i).transpose());
      if ((s.view.to_screen(l.x(), l.y()) - Eigen::Vector2d(m.x, m.y)).norm() <= 8) near = i;
    }
    const bool placed = near >= 0 && std::binary_search(p.placed.begin(), p.placed.end(), near);
    if (placed && ImGui::IsMouseClicked(ImGuiMouseButton_Right)) guarded(s, [&] { release_landmark(s, near); });
    ImGui::SetTooltip(placed ? "Placed landmark: drag it again, or right-click to give it back to dlib"
                             : "Landmarks: drag a green point that dlib misplaced; the fit is redone");
  }
  return true;
}

}  // namespace mien::studio
