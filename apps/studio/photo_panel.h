#pragma once
// A reference photo behind the portrait (issue 13): dlib finds the face's 68 landmarks, the face
// kit is fitted to them (PhotoFitter: head pose, face shape, expression), the photo is aligned to
// the portrait by those landmarks and drawn under it; "Fit to photo" poses the portrait (and
// every face) with the photo's expression; in "Landmarks" mode a misplaced landmark is dragged
// and the fit redone on release. Opening a photo from the UI runs on a worker thread (dlib's
// model takes seconds to load, its detector ~0.1 s); sessions keep the photo with its landmarks.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "mien/core/image.h"
#include "mien/photo/photo.h"

struct ImDrawList;

namespace mien::studio {

struct AppState;
struct PhotoJob;  ///< a photo being read on a worker thread (photo_panel.cpp)

struct PhotoRef {
  std::string path;
  RgbImage image;
  std::uint64_t version = 0;  ///< bumps when `image` changes: the main loop uploads the texture.
  unsigned texture = 0;       ///< the image's GL texture (set by the main loop; 0: none yet).
  float opacity = 0.45f;
  bool show = true;
  bool edit_landmarks = false;  ///< the portrait canvas drags landmarks instead of portrait points.
  Eigen::MatrixXd landmarks;    ///< 68×2 pixels (x right, y down): dlib's, or as dragged.
  std::vector<int> placed;      ///< landmarks the user dragged (sorted): trusted more by the fit.
  Eigen::MatrixXd detected;     ///< 68×2: dlib's own landmarks (a placed one is released back to it).
  PhotoFit fit;
  /// Photo pixel → portrait space (cm): A·(x, −y) + t, the 2D similarity that puts the photo's
  /// landmarks on the default face's posed landmark points.
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  int dragging = -1;  ///< the landmark being dragged, or -1.
  bool loaded() const { return image.width > 0; }
};

/// The opacity slider draws its value as a fill of this colour behind its label (no handle over
/// the text), ending at opacity_fill_end: where the handle's centre would be, so a click at x
/// sets the value whose fill ends at x.
inline constexpr std::uint32_t kOpacityFill = 0xFFB27042;  // IM_COL32(66, 112, 178, 255): a mid blue
float opacity_fill_end(float left, float right, float opacity);

/// Loads an image, finds the largest face and fits the kit to it, now. Throws (one line naming
/// the file) when it cannot be read or has no face; the previous photo is kept then.
void open_photo(AppState& s, const std::string& path);
/// The same on a worker thread (the UI's File menu and drops): the photo replaces the open one
/// when done (poll_photo_job), an error shows in the status line. One job at a time.
void start_open_photo(AppState& s, const std::string& path);
/// Installs a finished job's photo (or its error); called every frame.
void poll_photo_job(AppState& s);
bool photo_job_running(const AppState& s);
/// The file the running job reads (empty when none).
std::string photo_job_path(const AppState& s);
/// Blocks until the running job is done (at most `timeout_s`), then polls it (tests).
void wait_photo_job(AppState& s, double timeout_s);
void close_photo(AppState& s);
/// Fits again to s.photo.landmarks (after a drag) and re-aligns the photo.
void refit_photo(AppState& s);
/// Releases a placed landmark: back to where dlib found it, trusted as dlib's, refitted.
void release_landmark(AppState& s, int landmark);
/// Poses the portrait with the photo's expression (the default face's portrait for the fitted
/// weights), pins released: one undo step.
void fit_portrait_to_photo(AppState& s);

/// The photo as a session stores it: {"path", "landmarks": [x0, y0, … 136 pixels], "detected":
/// [dlib's, 136], "placed": [landmark ids], "opacity", "show"} (the landmarks are kept, so
/// reopening needs no detection).
nlohmann::json photo_session_json(const PhotoRef& p);
/// The photo of a session as parse_session checks it, before anything is read.
struct SessionPhoto {
  std::string path;
  Eigen::MatrixXd landmarks;  ///< 68×2
  Eigen::MatrixXd detected;   ///< 68×2 (older sessions: the landmarks)
  std::vector<int> placed;
  float opacity = 0.45f;
  bool show = true;
};
/// Parses a session's "photo"; throws InvalidInput naming `name` and the field.
SessionPhoto parse_session_photo(const nlohmann::json& j, const std::string& name);
/// Opens a session's photo with its stored landmarks (no detection: fast, no dlib).
/// Throws (one line naming the image) when the image cannot be read.
void open_session_photo(AppState& s, const SessionPhoto& sp);

/// Photo pixel → portrait space (cm), and back.
Eigen::Vector2d photo_to_portrait(const PhotoRef& p, const Eigen::Vector2d& px);
Eigen::Vector2d portrait_to_photo(const PhotoRef& p, const Eigen::Vector2d& cm);

/// How well the face kit fits the photo's landmarks, in words a user reads (PhotoFit::reprojection
/// is the mean landmark miss over the outer eye corners' distance): "landmarks off by 3.4%
/// of the eye span on average" for 0.034; "reprojection error 0.034" meant nothing to a new user.
std::string photo_fit_words(double reprojection);

/// True for the file names open_photo takes (.jpg, .jpeg, .png, .bmp; a drop routes by it).
bool is_image_path(const std::string& path);

/// The photo's row above the portrait canvas (only when a photo is open): opacity, Fit to photo,
/// Landmarks, Close.
void draw_photo_controls(AppState& s);
/// Draws the photo under the portrait (and its landmarks in Landmarks mode).
void draw_photo_under(AppState& s, ImDrawList* dl);
/// The canvas's mouse in Landmarks mode (press near a landmark, drag, release refits). Returns
/// true when the canvas belongs to the landmarks (the portrait's own picking is skipped).
bool photo_canvas_input(AppState& s, bool hovered, bool activated, bool active, bool deactivated);

}  // namespace mien::studio
