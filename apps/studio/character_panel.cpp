#include "character_panel.h"

#include <imgui.h>
#include <imgui_stdlib.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "character_cache.h"
#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/fit/fit.h"
#include "mien/fit/surface.h"
#include "mien/import/rig_file.h"
#include "mien/io/file.h"
#include "mien/io/path.h"
#include "mien/landmarks/mesh_landmarks.h"

namespace mien::studio {

namespace fs = std::filesystem;
using nlohmann::json;

/// One fit on its worker thread. The thread writes stage/fraction/result under `mu`; the main
/// thread reads them and picks the result up once `finished` is set.
struct CharacterJob {
  std::string path, name, cache_file;
  Eigen::MatrixXd landmarks;  ///< given landmarks (a Landmarks refit), else empty.
  bool refit = false;
  std::atomic<bool> cancel{false}, finished{false};
  std::mutex mu;
  std::string stage = "starting";
  double fraction = 0;
  std::string error;
  bool cancelled = false;
  std::optional<Character> result;
  std::string cache_error;
  std::thread thread;
};

namespace {

// A .glb whatever its case (mien rig --out takes HEAD.GLB too).
bool is_glb(const std::string& path) { return has_extension(path, ".glb"); }

std::string stem_of(const std::string& path) {
  std::string n = fs::path(path).filename().string();
  for (const char* ext : {".gz", ".obj", ".glb", ".gltf", ".fbx", ".dae", ".ply", ".rig"})
    if (n.size() > std::string(ext).size() && n.ends_with(ext)) n.resize(n.size() - std::string(ext).size());
  return n;
}

std::string kit_dir(const AppState& s) { return (s.data_dir.empty() ? default_data_dir() : s.data_dir) + "/ICT-FaceKit/FaceXModel"; }

// The rig of a character made a face the poser can hold; remembered by source path.
void register_character(AppState& s, const std::string& path, Character ch) {
  auto rig = std::make_shared<FaceRig>(ch.rig);
  rig->name = stem_of(path);
  s.character_rigs[path] = rig;
  character_studio(s).loaded[path] = std::move(ch);
}

void add_character_face(AppState& s, const std::string& path, const std::string& name = "") {
  add_face(s, FaceSpec{name.empty() ? stem_of(path) : name, {}, path});
  s.request_frame_all = true;
}

// Faces of `path` rebuilt from its (new) rig: the poser drops them and what follows, sync_faces
// adds them back.
void refresh_character_faces(AppState& s, const std::string& path) {
  for (size_t i = 0; i < s.posed_specs.size(); ++i)
    if (s.posed_specs[i].character == path) {
      s.posed_specs.resize(i);
      while (static_cast<int>(s.poser->faces().size()) > static_cast<int>(i))
        s.poser->remove_face(static_cast<int>(s.poser->faces().size()) - 1);
      break;
    }
  sync_faces(s);
  requery(s);
}

void start_job(AppState& s, const std::string& path, const Eigen::MatrixXd& landmarks, bool refit,
               const std::string& name = "") {
  auto job = std::make_unique<CharacterJob>();
  job->path = path;
  job->name = name.empty() ? stem_of(path) : name;  // a session's face keeps the name it was saved with
  job->landmarks = landmarks;
  job->refit = refit;
  job->cache_file = s.character_cache_dir.empty() ? "" : character_cache_file(s.character_cache_dir, path);
  CharacterJob* j = job.get();
  const FaceKit* kit = s.kit;
  const Database* db = s.db;
  const std::string kdir = kit_dir(s);
  j->thread = std::thread([j, kit, db, kdir] {
    auto progress = [j](const std::string& stage, double f) {
      std::lock_guard<std::mutex> lock(j->mu);
      j->stage = stage;
      j->fraction = std::clamp(f, 0.0, 1.0);
      return !j->cancel.load();
    };
    try {
      RigFileOptions opt;
      opt.landmarks = j->landmarks;
      opt.try_orientations = true;  // the studio asks for no frame: a head facing away, Z-up or lying is found too
      // dlib's model loads on first use: a file with its own blendshapes needs none.
      const LandmarkCallback detect = opt.landmarks.size() == 0 ? default_mesh_landmark_callback() : LandmarkCallback();
      RiggedFile r = rig_mesh_file(j->path, *kit, kdir, db->marker_layout, db->portrait_layout, detect, opt, progress);
      if (!j->cache_file.empty()) {
        progress("caching the rig", 1.0);
        try {
          create_folder(fs::path(j->cache_file).parent_path().string());
          // The rig as the cache holds it, so the face is posed and drawn now as when it opens
          // from the cache (float32, a flat-shaded file's split corners written once: drawn
          // smooth both times), made from what was written rather than by reading it again.
          Character cached;
          write_character(j->cache_file, r.character, r.source.mesh, &cached);
          r.character = std::move(cached);
        } catch (const std::exception& e) {  // the face still works; it is fitted again next time
          std::lock_guard<std::mutex> lock(j->mu);
          j->cache_error = e.what();
        }
      }
      std::lock_guard<std::mutex> lock(j->mu);
      j->result = std::move(r.character);
    } catch (const FitCancelled&) {
      std::lock_guard<std::mutex> lock(j->mu);
      j->cancelled = true;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(j->mu);
      std::string msg = e.what();
      if (msg.find(j->path) == std::string::npos) msg = j->path + ": " + msg;  // one line naming the file
      j->error = msg;
    }
    j->finished = true;
  });
  character_studio(s).jobs.push_back(std::move(job));
}

bool job_for(const AppState& s, const std::string& path) {
  if (!s.characters) return false;
  for (const auto& j : s.characters->jobs)
    if (j->path == path) return true;
  return false;
}

// Loads the cached rig of a file from folder `dir`, if there is one that reads back.
bool load_cached_from(AppState& s, const std::string& dir, const std::string& path) {
  if (dir.empty()) return false;
  const std::string file = character_cache_file(dir, path);
  if (!fs::exists(file)) return false;
  try {
    register_character(s, path, read_character(file, s.kit->expression_names()));
    return true;
  } catch (const std::exception&) {  // an unreadable cache entry: fit again (and overwrite it)
    return false;
  }
}

// Loads the cached rig of a file from the studio's cache; false when there is none.
bool load_cached(AppState& s, const std::string& path) { return load_cached_from(s, s.character_cache_dir, path); }

std::string absolute_path(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
}

}  // namespace

CharacterStudio::CharacterStudio() = default;

CharacterStudio::~CharacterStudio() {
  for (auto& j : jobs) j->cancel = true;
  for (auto& j : jobs)
    if (j->thread.joinable()) j->thread.join();
}

CharacterStudio& character_studio(AppState& s) {
  if (!s.characters) s.characters = std::make_shared<CharacterStudio>();
  return *s.characters;
}

bool is_character_path(const std::string& path) {
  const std::string e = lower_extension_under_gz(path);
  for (const char* x : {".obj", ".glb", ".gltf", ".fbx", ".dae", ".ply", ".stl", ".3ds", ".blend", ".x3d", ".off"})
    if (e == x) return true;
  return false;
}

void open_character(AppState& s, const std::string& given) {
  const std::string path = absolute_path(given);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw IoError(given + ": cannot read the file (no such file, or not a regular file)");
  if (job_for(s, path)) {
    notify(s, given + " is being fitted already");
    return;
  }
  for (const FaceSpec& f : s.doc.faces)
    if (f.character == path) {
      notify(s, given + " is posed already");
      return;
    }
  if (s.character_rigs.count(path)) {  // opened before (then removed): the same rig
    add_character_face(s, path);
    return;
  }
  if (is_glb(path) && is_character_file(path)) {  // mien rig's output
    register_character(s, path, read_character(path, s.kit->expression_names()));
    add_character_face(s, path);
    notify(s, "opened character " + given);
    return;
  }
  if (load_cached(s, path)) {
    add_character_face(s, path);
    notify(s, "opened character " + given + " (cached rig)");
    return;
  }
  start_job(s, path, {}, false);
  notify(s, "fitting " + given + " ...", NoticeKind::Progress);
}

bool character_jobs_running(const AppState& s) { return s.characters && !s.characters->jobs.empty(); }

void poll_character_jobs(AppState& s) {
  if (!s.characters) return;
  auto& jobs = s.characters->jobs;
  for (size_t k = 0; k < jobs.size();) {
    CharacterJob& j = *jobs[k];
    if (!j.finished) {
      ++k;
      continue;
    }
    j.thread.join();
    std::unique_ptr<CharacterJob> done = std::move(jobs[k]);
    jobs.erase(jobs.begin() + static_cast<long>(k));
    if (done->cancelled) {
      notify(s, "fit of " + done->name + " cancelled");
    } else if (!done->error.empty()) {
      report_error(s, done->error);  // the face was not added (or keeps its fit): nothing changed
      // Its "fitting ... ..." in the status line is over: the failure takes its place.
      if (s.notice.ends_with(" ...") && s.notice.find(done->name) != std::string::npos &&
          (s.notice.starts_with("fitting ") || s.notice.starts_with("refitting ")))
        notify(s, "failed: " + done->error, NoticeKind::Warning);
    } else if (done->result) {
      const bool refit = done->refit;
      // A file with its own ARKit shapes is not fitted: say what drives it.
      const bool own = done->result->method == "blendshapes";
      guarded(s, [&] {
        register_character(s, done->path, std::move(*done->result));
        if (refit) refresh_character_faces(s, done->path);
        else add_character_face(s, done->path, done->name);
        notify(s, (own ? "opened " + done->name + ": driven by its own ARKit blendshapes, no fit"
                       : (refit ? "refitted " : "fitted ") + done->name) +
                  (done->cache_error.empty() ? "" : " (not cached: " + done->cache_error + ")"),
               done->cache_error.empty() ? NoticeKind::Info : NoticeKind::Warning);
      });
      if (refit && s.characters->landmarks_face >= 0) set_landmarks_mode(s, s.characters->landmarks_face);
    }
  }
}

void wait_character_jobs(AppState& s, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (s.characters && std::chrono::steady_clock::now() < until) {
    bool all = true;
    for (const auto& j : s.characters->jobs) all = all && j->finished;
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  poll_character_jobs(s);
}

void cancel_character_jobs(AppState& s) {
  if (!s.characters) return;
  for (auto& j : s.characters->jobs) j->cancel = true;
}

void load_session_characters(AppState& s, Document& d, const std::string& session_path) {
  const std::string beside = session_path.empty() ? "" : session_characters_dir(session_path);
  std::vector<FaceSpec> kept;
  for (const FaceSpec& f : d.faces) {
    if (f.character.empty() || s.character_rigs.count(f.character)) {
      kept.push_back(f);
      continue;
    }
    std::error_code ec;
    if (!fs::is_regular_file(f.character, ec)) {
      notify(s, "character " + f.character + " not found: left out", NoticeKind::Warning);
      continue;
    }
    if (is_glb(f.character) && is_character_file(f.character)) {
      register_character(s, f.character, read_character(f.character, s.kit->expression_names()));
      kept.push_back(f);
    } else if (load_cached_from(s, beside, f.character) || load_cached(s, f.character)) {
      kept.push_back(f);
    } else if (!job_for(s, f.character)) {
      start_job(s, f.character, {}, false, f.name);  // joins the faces when done, under its name
    }
  }
  d.faces = kept;
}

void store_session_characters(const AppState& s, const std::string& session_path) {
  const std::string beside = session_characters_dir(session_path);
  const std::string previous = s.session_path.empty() ? "" : session_characters_dir(s.session_path);
  for (const FaceSpec& f : s.posed_specs) {
    if (f.character.empty() || is_glb(f.character)) continue;  // a rig file is its own
    std::error_code ec;
    std::string target;
    try {
      target = character_cache_file(beside, f.character);
    } catch (const std::exception&) {  // the mesh is gone: its rig stays where it is
      continue;
    }
    if (fs::exists(target, ec)) continue;  // same key, same file: stored already
    for (const std::string& dir : {s.character_cache_dir, previous}) {
      if (dir.empty()) continue;
      const std::string from = character_cache_file(dir, f.character);
      if (!fs::exists(from, ec)) continue;
      create_folder(beside);
      fs::copy_file(from, target + ".part", fs::copy_options::overwrite_existing);
      fs::rename(target + ".part", target);
      break;
    }
  }
}

std::string character_rig_file(const AppState& s, const std::string& path) {
  if (is_glb(path) && is_character_file(path)) return path;
  for (const std::string& dir : {s.session_path.empty() ? "" : session_characters_dir(s.session_path),
                                 s.character_cache_dir}) {
    if (dir.empty()) continue;
    try {
      const std::string f = character_cache_file(dir, path);
      if (fs::exists(f)) return f;
    } catch (const std::exception&) {  // the mesh is gone: no key
    }
  }
  if (is_glb(path)) return path;  // a glb with its own ARKit shapes
  throw InvalidInput(path + ": its rig is not in the studio's cache (open the character again)");
}

// ---- Landmarks mode ----

Eigen::Vector3d landmark_on(const CharacterStudio& c, int k, const Eigen::MatrixXd& V) {
  return c.landmark_at[k].on(V, c.landmark_tris);
}

void set_landmarks_mode(AppState& s, int face) {
  CharacterStudio& c = character_studio(s);
  c.landmarks_face = -1;
  c.dragging = -1;
  c.edited = false;
  if (face < 0 || face >= static_cast<int>(s.posed_specs.size())) return;
  const auto it = c.loaded.find(s.posed_specs[face].character);
  if (it == c.loaded.end() || it->second.landmarks.rows() != 68)
    throw InvalidInput(s.posed_specs[face].name + ": not a fitted character (it has no landmarks to edit)");
  c.landmarks_face = face;
  c.landmarks = it->second.landmarks;
  // Each landmark as a point of a triangle, so it rides on the posed face the view shows.
  const FaceRig& rig = *s.poser->faces()[face].rig;
  c.landmark_tris = rig.mesh.triangles();
  c.landmark_at.resize(68);
  for (int k = 0; k < 68; ++k)
    c.landmark_at[k] = closest_point_exhaustive(rig.rest(), c.landmark_tris, c.landmarks.row(k).transpose());
}

namespace {
// The ray from the camera through a pixel of face `face`'s viewport (world, cm).
void pixel_ray(const AppState& s, int face, double px, double py, Eigen::Vector3d& o, Eigen::Vector3d& d) {
  const Rect r = face_viewport(s, face);
  const Eigen::Matrix4d M = camera_matrix(s.camera, r.w / std::max(r.h, 1.0f)).cast<double>();
  const Eigen::Matrix4d inv = M.inverse();
  const double x = 2 * (px - r.x) / r.w - 1, y = 1 - 2 * (py - r.y) / r.h;
  const Eigen::Vector4d n = inv * Eigen::Vector4d(x, y, -1, 1), f = inv * Eigen::Vector4d(x, y, 1, 1);
  o = n.head<3>() / n.w();
  d = (f.head<3>() / f.w() - o).normalized();
}
}  // namespace

bool drag_landmark_to(AppState& s, int i, double px, double py) {
  CharacterStudio& c = character_studio(s);
  if (c.landmarks_face < 0 || i < 0 || i >= c.landmarks.rows()) return false;
  // Cast onto the posed mesh the view shows; the fit takes the same surface point at rest.
  const Face& face = s.poser->faces()[c.landmarks_face];
  Eigen::Vector3d o, d;
  pixel_ray(s, c.landmarks_face, px, py, o, d);
  const std::optional<RayHit> hit = first_ray_hit(face.posed, c.landmark_tris, o, d);
  if (!hit) return false;
  c.landmark_at[i] = hit->at;
  c.landmarks.row(i) = landmark_on(c, i, face.rest).transpose();
  c.edited = true;
  return true;
}

void refit_with_landmarks(AppState& s) {
  CharacterStudio& c = character_studio(s);
  if (c.landmarks_face < 0) return;
  const std::string path = s.posed_specs[c.landmarks_face].character;
  if (job_for(s, path)) return;
  start_job(s, path, c.landmarks, true);
  c.edited = false;
  notify(s, "refitting " + stem_of(path) + " with the edited landmarks ...", NoticeKind::Progress);
}

json characters_json(const AppState& s) {
  json faces = json::array();
  for (int i = 0; i < static_cast<int>(s.posed_specs.size()) && i < static_cast<int>(s.poser->faces().size()); ++i) {
    const FaceSpec& f = s.posed_specs[i];
    if (f.character.empty()) continue;
    const Face& face = s.poser->faces()[i];
    json j = {{"face", i}, {"name", f.name}, {"file", f.character}, {"vertices", face.rig->num_vertices()}};
    if (s.characters) {
      const auto it = s.characters->loaded.find(f.character);
      if (it != s.characters->loaded.end()) {
        j["method"] = it->second.method;
        j["landmark_source"] = it->second.landmark_source;
        j["landmarks"] = it->second.landmarks.rows();
      }
    }
    if (!s.character_cache_dir.empty()) {
      try {
        j["cache_file"] = character_cache_file(s.character_cache_dir, f.character);
      } catch (const std::exception&) {
      }
    }
    double max_d = 0;
    for (Eigen::Index v = 0; v < face.posed.rows(); ++v) max_d = std::max(max_d, (face.posed.row(v) - face.rest.row(v)).norm());
    j["max_displacement_cm"] = max_d;
    if (!face.rig->portrait.empty()) {
      const Eigen::RowVectorXd P = face.rig->portrait_row(face.posed);
      j["portrait_posed"] = std::vector<double>(P.data(), P.data() + P.size());
    }
    faces.push_back(j);
  }
  json jobs = json::array();
  if (s.characters)
    for (const auto& jp : s.characters->jobs) {
      std::lock_guard<std::mutex> lock(jp->mu);
      jobs.push_back({{"file", jp->path}, {"stage", jp->stage}, {"fraction", jp->fraction}});
    }
  json out = {{"faces", faces}, {"jobs", jobs}};
  if (s.characters) out["landmarks_face"] = s.characters->landmarks_face;
  return out;
}

// ---- UI ----

void draw_character_menu_items(AppState& s) {
  if (ImGui::MenuItem("Open character...")) {
    CharacterStudio& c = character_studio(s);
    c.open_dialog = true;
    if (c.path_input.empty()) c.path_input = s.data_dir.empty() ? "" : s.data_dir + "/";
  }
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("A head mesh (OBJ, glTF/GLB, FBX, DAE, PLY, ...) fitted and rigged, or a rig .glb from mien rig.\n"
                      "You can also drop the file on the window.");
}

namespace {

void draw_open_dialog(AppState& s, CharacterStudio& c) {
  if (c.open_dialog) {
    ImGui::OpenPopup("Open character");
    c.open_dialog = false;
  }
  ImGui::SetNextWindowSize(ImVec2(560, 0), ImGuiCond_Appearing);
  if (!ImGui::BeginPopupModal("Open character", nullptr, ImGuiWindowFlags_NoSavedSettings)) return;
  ImGui::TextUnformatted("Head mesh (OBJ, glTF/GLB, FBX, DAE, PLY, ...) or a rig .glb from mien rig:");
  ImGui::SetNextItemWidth(-1);
  if (ImGui::IsWindowAppearing() || !ImGui::IsAnyItemActive()) ImGui::SetKeyboardFocusHere();
  bool enter = ImGui::InputText("##character_path", &c.path_input, ImGuiInputTextFlags_EnterReturnsTrue);
  enter = enter || ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Enter), false) ||
          ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_KeyPadEnter), false);
  if (ImGui::Button("Open", ImVec2(120, 0)) || enter) {
    const std::string p = c.path_input;
    ImGui::CloseCurrentPopup();
    guarded(s, [&] { open_character(s, p); });
  }
  ImGui::SameLine();
  if (ImGui::Button("Cancel", ImVec2(120, 0)) || ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape)))
    ImGui::CloseCurrentPopup();
  ImGui::EndPopup();
}

void remember_item(AppState& s, const std::string& name) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  s.widgets[name] = Rect{a.x, a.y, b.x - a.x, b.y - a.y};
}

// Progress of every fit, over the bottom of the faces view: it never blocks the rest of the UI.
void draw_jobs(AppState& s, CharacterStudio& c) {
  if (c.jobs.empty()) return;
  const Rect& r = s.faces_rect;
  ImGui::SetNextWindowPos(ImVec2(r.x + 10, r.y + r.h - 10), ImGuiCond_Always, ImVec2(0, 1));
  ImGui::SetNextWindowBgAlpha(0.9f);
  ImGui::Begin("##character_jobs", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav);
  for (size_t k = 0; k < c.jobs.size(); ++k) {
    CharacterJob& j = *c.jobs[k];
    std::string stage;
    double f = 0;
    {
      std::lock_guard<std::mutex> lock(j.mu);
      stage = j.stage;
      f = j.fraction;
    }
    ImGui::PushID(static_cast<int>(k));
    ImGui::Text("%s %s: %s", j.refit ? "Refitting" : "Fitting", j.name.c_str(), stage.c_str());
    ImGui::ProgressBar(static_cast<float>(f), ImVec2(std::max(200.0f, std::min(r.w - 140, 380.0f)), 0));
    remember_item(s, "character/progress/" + std::to_string(k));
    ImGui::SameLine();
    if (j.cancel) ImGui::TextDisabled("cancelling");
    else if (ImGui::Button("Cancel")) j.cancel = true;
    remember_item(s, "character/cancel/" + std::to_string(k));
    ImGui::PopID();
  }
  ImGui::End();
  // No need to force frames: the idle loop wakes 4 times a second, enough for a progress bar.
}

// Buttons over each fitted character's viewport, and the landmarks of the one in Landmarks mode.
void draw_landmarks(AppState& s, CharacterStudio& c) {
  if (c.landmarks_face >= static_cast<int>(s.posed_specs.size()) ||
      (c.landmarks_face >= 0 && s.posed_specs[c.landmarks_face].character.empty()))
    c.landmarks_face = -1, c.dragging = -1;
  for (int i = 0; i < static_cast<int>(s.posed_specs.size()) && i < static_cast<int>(s.poser->faces().size()); ++i) {
    const auto it = c.loaded.find(s.posed_specs[i].character);
    if (s.posed_specs[i].character.empty() || it == c.loaded.end() || it->second.landmarks.rows() != 68) continue;
    const Rect v = face_viewport(s, i);
    ImGui::SetNextWindowPos(ImVec2(v.x + 8, v.y + 30), ImGuiCond_Always);
    ImGui::SetNextWindowBgAlpha(0.6f);
    const std::string id = "##character_tools" + std::to_string(i);
    ImGui::Begin(id.c_str(), nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings |
                     ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav);
    bool on = c.landmarks_face == i;
    if (ImGui::Checkbox("Landmarks", &on)) guarded(s, [&] { set_landmarks_mode(s, on ? i : -1); });
    remember_item(s, "character/landmarks/" + std::to_string(i));
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip("Show the 68 landmarks the fit used on the mesh (at rest); drag one along the surface\n"
                        "and release to fit again with the edited landmarks.");
    ImGui::End();
  }
  if (c.landmarks_face < 0) return;
  const int fi = c.landmarks_face;
  const Rect v = face_viewport(s, fi);
  ImDrawList* dl = ImGui::GetForegroundDrawList();
  dl->PushClipRect(ImVec2(v.x, v.y), ImVec2(v.x + v.w, v.y + v.h), true);
  const ImGuiIO& io = ImGui::GetIO();
  int hovered = -1;
  double best = 9;
  std::vector<Eigen::Vector2d> on_screen(68);
  for (int k = 0; k < 68; ++k) {
    on_screen[k] = face_point_on_screen(s, fi, landmark_on(c, k, s.poser->faces()[fi].posed));
    const double d = (on_screen[k] - Eigen::Vector2d(io.MousePos.x, io.MousePos.y)).norm();
    if (d < best) best = d, hovered = k;
  }
  for (int k = 0; k < 68; ++k) {
    const ImVec2 p(static_cast<float>(on_screen[k].x()), static_cast<float>(on_screen[k].y()));
    const bool hot = k == c.dragging || (c.dragging < 0 && k == hovered);
    dl->AddCircleFilled(p, hot ? 5.5f : 3.5f, hot ? IM_COL32(255, 150, 20, 255) : IM_COL32(60, 230, 120, 255));
    dl->AddCircle(p, hot ? 5.5f : 3.5f, IM_COL32(10, 20, 10, 255));
  }
  dl->PopClipRect();
  // A press on a landmark starts its drag (the faces view then leaves the camera alone).
  const bool in_view = v.contains(io.MousePos.x, io.MousePos.y);
  if (c.dragging < 0 && hovered >= 0 && in_view && ImGui::IsMouseClicked(0) && !ImGui::IsPopupOpen(nullptr, ImGuiPopupFlags_AnyPopupId))
    c.dragging = hovered;
  if (c.dragging >= 0) {
    if (ImGui::IsMouseDown(0)) {
      drag_landmark_to(s, c.dragging, io.MousePos.x, io.MousePos.y);
    } else {
      c.dragging = -1;
      if (c.edited) guarded(s, [&] { refit_with_landmarks(s); });
    }
  }
}

}  // namespace

void draw_character_panel(AppState& s) {
  CharacterStudio& c = character_studio(s);
  poll_character_jobs(s);
  draw_open_dialog(s, c);
  draw_jobs(s, c);
  draw_landmarks(s, c);
}

}  // namespace mien::studio
