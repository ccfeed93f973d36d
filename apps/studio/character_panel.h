#pragma once
// Your own character in the studio: File → Open character… or a mesh dropped on the window.
// A rig .glb (mien rig's) loads at once, as does a cached fit; a mesh with ARKit blendshapes is
// driven by them; any other mesh is fitted on a worker thread (progress, stage, Cancel) and
// joins the faces when done. The rig is cached (character_cache.h) so reopening does not refit.
// Landmarks mode: a fitted character's 68 landmarks drawn on its mesh; dragging one along the
// surface and releasing refits with the edited landmarks (on the worker thread).
#include <Eigen/Core>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app_state.h"
#include "mien/character/rig.h"
#include "mien/fit/fit.h"

namespace mien::studio {

struct CharacterJob;

/// The characters' part of the studio state (AppState::characters).
struct CharacterStudio {
  CharacterStudio();
  ~CharacterStudio();  ///< cancels and joins every running fit.
  std::vector<std::unique_ptr<CharacterJob>> jobs;   ///< running or finished, not yet picked up.
  std::map<std::string, Character> loaded;           ///< by source path: method, frame, landmarks.
  bool open_dialog = false;                          ///< open the path dialog next frame.
  std::string path_input;
  // Landmarks mode.
  int landmarks_face = -1;      ///< the face shown with its landmarks (-1: the mode is off).
  Eigen::MatrixXd landmarks;    ///< 68×3 (cm, kit frame) being edited, on the rest mesh.
  Eigen::MatrixXi landmark_tris;            ///< the character's triangles.
  std::vector<SurfacePoint> landmark_at;    ///< 68: where on those triangles each landmark lies.
  int dragging = -1;            ///< the landmark being dragged, or -1.
  bool edited = false;          ///< moved since the last fit.
};

/// Returns s.characters, made on first use.
CharacterStudio& character_studio(AppState& s);

/// Opens a character file: a rig .glb loads at once, a cached rig of the same file (path, size,
/// mtime) too; anything else starts a fit (or the file's own ARKit blendshapes) on a worker
/// thread, and the face is added when it is done. Throws IoError / InvalidInput naming the
/// file when it cannot be read.
void open_character(AppState& s, const std::string& path);

/// True for a file the studio opens as a character (not a session): by extension.
bool is_character_path(const std::string& path);

/// True while a fit runs or its result waits to be picked up.
bool character_jobs_running(const AppState& s);
/// Picks up finished fits: the face added (or refreshed after a Landmarks refit), errors into
/// s.error (one line naming the file), a cancel into s.notice. Called every frame.
void poll_character_jobs(AppState& s);
/// Blocks until every fit is done (or timeout_s passes), then picks them up (tests).
void wait_character_jobs(AppState& s, double timeout_s);
/// Asks every running fit to stop.
void cancel_character_jobs(AppState& s);

/// Before a session becomes the document: loads its characters' rigs (cached), starts a fit for
/// any without one (the face joins when done) and takes such faces out of `d` meanwhile.
/// session_path: the session's file; its rigs are looked for first in the folder beside it
/// (session_characters_dir), then in the studio's cache.
void load_session_characters(AppState& s, Document& d, const std::string& session_path = "");
/// When a session is saved to session_path: each of its characters' rigs (from the studio's
/// cache, or the folder of the session it was opened from) is copied into the folder beside it,
/// so the session reopens without fitting on another account or machine. Throws IoError.
void store_session_characters(const AppState& s, const std::string& session_path);
/// The rig .glb of a character face's file: the file itself when it is a rig, else its rig
/// beside the session or in the studio's cache. Throws InvalidInput naming the file when none.
std::string character_rig_file(const AppState& s, const std::string& path);

/// Landmarks mode: starts it on face `face` (a fitted character) or stops it (-1).
void set_landmarks_mode(AppState& s, int face);
/// Moves landmark i of the face in Landmarks mode onto its rest mesh where the ray from the
/// camera through screen pixel (px, py) first meets it; false when the ray misses the mesh.
bool drag_landmark_to(AppState& s, int i, double px, double py);
/// Refits the character in Landmarks mode with its edited landmarks (given landmarks), on the
/// worker thread; the face is refreshed when done.
void refit_with_landmarks(AppState& s);

/// Landmark k of the character in Landmarks mode on vertices V (its rest or posed mesh).
Eigen::Vector3d landmark_on(const CharacterStudio& c, int k, const Eigen::MatrixXd& V);

/// The state report's "characters": each character face (index, name, file, method, vertices,
/// its posed portrait points and largest displacement from rest) and the running fits.
nlohmann::json characters_json(const AppState& s);

/// File menu items ("Open character…").
void draw_character_menu_items(AppState& s);
/// The path dialog, each running fit's progress bar + stage + Cancel, the Landmarks mode's
/// points and drags over the faces view. Called once a frame after the panels.
void draw_character_panel(AppState& s);

}  // namespace mien::studio
