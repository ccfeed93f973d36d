#include "photo_panel.h"

#include <imgui.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>

#include "app_state.h"
#include "panels.h"
#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/facekit/facekit.h"
#include "mien/landmarks/landmarks.h"

namespace mien::studio {
namespace {

// dlib's model takes seconds to load: once per process, on first use.
const LandmarkDetector& detector() {
  static std::unique_ptr<LandmarkDetector> d;
  if (!d) d = std::make_unique<LandmarkDetector>();
  return *d;
}

const PhotoFitter& fitter(const FaceKit& kit) {
  static const FaceKit* for_kit = nullptr;
  static std::unique_ptr<PhotoFitter> f;
  if (!f || for_kit != &kit) {
    f = std::make_unique<PhotoFitter>(kit, read_landmark_layout(default_layout_dir() + "/landmarks68.csv", kit.num_vertices()));
    for_kit = &kit;
  }
  return *f;
}

// The 2D similarity (Umeyama) taking points a (n×2) onto b (n×2): b ≈ A·a + t.
void similarity_2d(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, Eigen::Matrix2d& A, Eigen::Vector2d& t) {
  const Eigen::RowVector2d ma = a.colwise().mean(), mb = b.colwise().mean();
  const Eigen::MatrixXd ca = a.rowwise() - ma, cb = b.rowwise() - mb;
  const Eigen::Matrix2d C = cb.transpose() * ca / static_cast<double>(a.rows());
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix2d S = Eigen::Matrix2d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) S(1, 1) = -1;
  const Eigen::Matrix2d R = svd.matrixU() * S * svd.matrixV().transpose();
  const double var = ca.rowwise().squaredNorm().mean();
  const double scale = var > 0 ? (svd.singularValues().asDiagonal() * S).trace() / var : 1.0;
  A = scale * R;
  t = mb.transpose() - A * ma.transpose();
}

// Fits the kit to the photo's landmarks and aligns the photo to the default face's landmarks
// posed with the fitted expression (so the photo sits where "Fit to photo" puts the portrait).
void fit_and_align(AppState& s, PhotoRef& p) {
  const PhotoFitter& f = fitter(*s.kit);
  p.fit = f.fit(p.landmarks);
  const Eigen::MatrixXd M = f.model_points(Eigen::VectorXd::Zero(s.kit->num_identities()), p.fit.weights, p.fit.vertex);
  Eigen::MatrixXd q(68, 2);
  q.col(0) = p.landmarks.col(0);
  q.col(1) = -p.landmarks.col(1);
  similarity_2d(q, M.leftCols(2), p.A, p.t);
}

ImVec2 v2(const Eigen::Vector2d& q) { return ImVec2(static_cast<float>(q.x()), static_cast<float>(q.y())); }

}  // namespace

bool is_image_path(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".bmp";
}

Eigen::Vector2d photo_to_portrait(const PhotoRef& p, const Eigen::Vector2d& px) {
  return p.A * Eigen::Vector2d(px.x(), -px.y()) + p.t;
}

Eigen::Vector2d portrait_to_photo(const PhotoRef& p, const Eigen::Vector2d& cm) {
  const Eigen::Vector2d q = p.A.inverse() * (cm - p.t);
  return {q.x(), -q.y()};
}

void open_photo(AppState& s, const std::string& path) {
  PhotoRef p;
  p.path = path;
  p.image = read_image(path);
  const auto found = detector().detect(p.image);
  if (!found) throw InvalidInput(path + ": no face found");
  p.landmarks = found->points;
  fit_and_align(s, p);
  p.opacity = s.photo.opacity;
  p.version = s.photo.version + 1;
  p.texture = s.photo.texture;  // the main loop replaces its content
  s.photo = std::move(p);
  s.notice = "photo " + path + ": reprojection error " + std::to_string(s.photo.fit.reprojection).substr(0, 5) +
             "; Fit to photo poses the portrait";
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
  fit_and_align(s, s.photo);
}

void fit_portrait_to_photo(AppState& s) {
  if (!s.photo.loaded()) throw InvalidInput("no reference photo is open (File → Open reference photo…)");
  push_undo(s);
  s.doc.portrait = s.solver->refiner().portrait_of_weights(s.photo.fit.weights);
  s.doc.pinned.clear();
  s.selection.clear();
  requery(s);
  s.notice = "posed from the photo " + s.photo.path;
}

void draw_photo_controls(AppState& s) {
  PhotoRef& p = s.photo;
  if (!p.loaded()) return;
  ImGui::Checkbox("Photo", &p.show);
  s.widgets["photo/show"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                 ImGui::GetItemRectSize().y};
  same_line_if_fits(110);
  ImGui::SetNextItemWidth(110);
  ImGui::SliderFloat("##opacity", &p.opacity, 0.0f, 1.0f, "opacity %.2f");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("The photo's opacity under the portrait");
  same_line_if_fits(95);
  if (ImGui::Button("Fit to photo")) guarded(s, [&] { fit_portrait_to_photo(s); });
  s.widgets["photo/fit"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y, ImGui::GetItemRectSize().x,
                                ImGui::GetItemRectSize().y};
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("Pose the portrait and every face with the photo's expression (reprojection error %.3f)",
                      p.fit.reprojection);
  same_line_if_fits(105);
  ImGui::Checkbox("Landmarks", &p.edit_landmarks);
  s.widgets["photo/landmarks"] = Rect{ImGui::GetItemRectMin().x, ImGui::GetItemRectMin().y,
                                      ImGui::GetItemRectSize().x, ImGui::GetItemRectSize().y};
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Show dlib's 68 landmarks; drag one that is misplaced and the fit is redone");
  same_line_if_fits(20);
  if (ImGui::SmallButton("x")) close_photo(s);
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
  if (p.edit_landmarks)
    for (int i = 0; i < p.landmarks.rows(); ++i) {
      const ImVec2 q = screen(p.landmarks(i, 0), p.landmarks(i, 1));
      dl->AddCircleFilled(q, i == p.dragging ? 4.5f : 3.0f, IM_COL32(40, 180, 80, 230), 12);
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
    p.dragging = -1;
    // The photo's alignment follows the fit; the dragged point stays where it was dropped
    // in the photo's pixels.
    guarded(s, [&] {
      refit_photo(s);
      s.notice = "landmark moved: refitted (reprojection error " + std::to_string(p.fit.reprojection).substr(0, 5) + ")";
    });
  }
  if (hovered && p.dragging < 0) ImGui::SetTooltip("Landmarks: drag a green point that dlib misplaced; the fit is redone");
  return true;
}

}  // namespace mien::studio
