#include "session.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "mien/io/json_error.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "character_panel.h"

namespace mien::studio {

using nlohmann::json;

namespace {

json rect_json(const Rect& r) { return {r.x, r.y, r.w, r.h}; }

// Each point as [index, x, y] (cm): where it was when released, or where propagation put it.
json points_at_json(const std::vector<std::pair<int, Eigen::Vector2d>>& r) {
  json out = json::array();
  for (const auto& [i, at] : r) out.push_back({i, at.x(), at.y()});
  return out;
}

json toggles_json(const Toggles& t) {
  return {{"propagation", t.propagation},       {"propagation_scope", scope_name(t.propagation_scope)},
          {"propagation_similar", t.propagation_similar},
          {"symmetric", t.symmetric},
          {"show_neighbors", t.show_neighbors}, {"wireframe", t.wireframe},
          {"show_markers", t.show_markers},     {"outline", t.outline},
          {"deformer", t.marker_deformer ? "markers" : "blendshapes"},
          {"solver", t.paper_solver ? "paper" : "refine"}, {"hold_pinned", t.hold_pinned}};
}

// Each held region as {"region", "at": [x, y per point], "weights": [...]}.
json held_json(const std::vector<HeldRegion>& held) {
  json out = json::array();
  for (const HeldRegion& h : held)
    out.push_back({{"region", h.region},
                   {"at", std::vector<double>(h.at.data(), h.at.data() + h.at.size())},
                   {"weights", std::vector<double>(h.weights.data(), h.weights.data() + h.weights.size())}});
  return out;
}

}  // namespace

json session_json(const AppState& s) {
  json faces = json::array();
  for (const FaceSpec& f : s.doc.faces) {
    json fj = {{"name", f.name}, {"identity", f.identity}};
    if (!f.character.empty()) fj["character"] = f.character;  // optional: older sessions load as they were
    faces.push_back(fj);
  }
  const Camera& c = s.camera;
  json j = {{"format", "mien-studio-session"},
          {"version", 1},
          {"portrait", std::vector<double>(s.doc.portrait.data(), s.doc.portrait.data() + s.doc.portrait.size())},
          {"faces", faces},
          {"toggles", toggles_json(s.doc.toggles)},
          {"pinned", s.doc.pinned},
          {"released", points_at_json(s.doc.released)},
          {"predicted", points_at_json(s.doc.predicted)},
          {"held", held_json(s.doc.held)},
          {"animation", animation_json(s.doc.animation)},
          {"camera",
           {{"target", {c.target.x(), c.target.y(), c.target.z()}},
            {"yaw", c.yaw},
            {"pitch", c.pitch},
            {"distance", c.distance}}}};
  if (s.photo.loaded()) j["photo"] = photo_session_json(s.photo);  // optional: older sessions have none
  return j;
}

Document parse_session(const json& j, const AppState& s, const std::string& name, Camera* camera) {
  Document d = parse_session(j, s.db->num_points(), s.kit->num_identities(), name, camera);
  for (const HeldRegion& h : d.held) {  // what the 5-argument form cannot know: the layout's regions, the kit's weights
    const std::vector<int> pts = s.db->portrait_layout.in_region(h.region);
    if (pts.empty()) throw InvalidInput(name + ": held region '" + printable(h.region) + "' is not a portrait region");
    if (h.at.size() != 2 * static_cast<Eigen::Index>(pts.size()))
      throw InvalidInput(name + ": held region " + h.region + " has " + std::to_string(h.at.size()) +
                         " numbers in \"at\", its " + std::to_string(pts.size()) + " points need " +
                         std::to_string(2 * pts.size()));
    if (h.weights.size() != s.kit->num_expressions())
      throw InvalidInput(name + ": held region " + h.region + " has " + std::to_string(h.weights.size()) +
                         " weights, the face kit " + std::to_string(s.kit->num_expressions()));
  }
  for (size_t i = 0; i < d.animation.keys.size(); ++i)  // the count the 5-argument form cannot know
    if (d.animation.keys[i].weights.size() != s.kit->num_expressions())
      throw InvalidInput(name + ": animation key " + std::to_string(i) + " has " +
                         std::to_string(d.animation.keys[i].weights.size()) + " weights, the face kit " +
                         std::to_string(s.kit->num_expressions()));
  return d;
}

void save_session(const AppState& s, const std::string& path) {
  // The default folder (XDG data home) does not exist on a fresh account or a moved build.
  if (const auto parent = std::filesystem::path(path).parent_path(); !parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);  // a failure shows as the write's own error
  }
  write_file_atomic(path, session_json(s).dump(1) + "\n", WriteOptions{.keep_backup = true});
  store_session_characters(s, path);  // its characters' rigs beside it (character_panel)
}

json read_session_json(const std::string& path) {
  // A session is a few KB; 64 MB is far past any real one and stops a wrong file early.
  const std::string text = read_file(path, 64ull << 20);
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range.406 for 1e400
    throw InvalidInput(path + ": not JSON (" + json_error_text(e.what()) + ")");
  }
}

void open_session_at_start(AppState& s, const std::string& path) {
  std::error_code ec;  // not_found only: an unreadable parent (file_type::none) is open_session's error
  if (std::filesystem::symlink_status(path, ec).type() == std::filesystem::file_type::not_found) {
    s.session_path = path;
    notify(s, "new session: " + path + " does not exist yet, Ctrl+S saves it there");
    return;
  }
  s.notice.clear();
  open_session(s, path);
  // As the Open dialog says it; a character being fitted keeps its "fitting ..." notice.
  if (s.notice.empty()) notify(s, "opened " + path);
}

void open_session(AppState& s, const std::string& path) {
  const json j = read_session_json(path);
  Camera cam = s.camera;
  Document d = parse_session(j, s, path, &cam);
  std::optional<SessionPhoto> photo;
  if (j.contains("photo")) photo = parse_session_photo(j["photo"], path);  // checked before anything changes
  // A character whose mesh is gone is left out (the rest of the session opens): an error naming
  // the face and the file, not a notice the "opened ..." after it would hide.
  std::string left_out;
  for (const FaceSpec& f : d.faces) {
    std::error_code ec;
    if (f.character.empty() || s.character_rigs.count(f.character) || std::filesystem::is_regular_file(f.character, ec))
      continue;
    std::string line = "face '" + f.name + "' (its character " + f.character + " is missing)";
    for (char& c : line)
      if (static_cast<unsigned char>(c) < 0x20) c = '?';  // one line, whatever the file holds
    left_out += (left_out.empty() ? "" : "; ") + line;
  }
  load_session_characters(s, d, path);  // cached rigs load now; the others are fitted and come in when done
  push_undo(s);
  try {
    set_document(s, d);
  } catch (...) {
    s.doc = s.undo_stack.back();
    s.undo_stack.pop_back();
    sync_faces(s);
    throw;
  }
  s.camera = cam;
  s.camera_framed = true;
  s.framed_faces = static_cast<int>(s.doc.faces.size());  // the session's camera, not a reframe
  s.session_path = path;
  // The rest of the session is open: the dialog must not say that nothing was changed.
  const std::string opened = "The rest of the session was opened in place of what was open (Ctrl+Z brings back its portrait and faces).";
  if (!left_out.empty()) report_error(s, path + ": opened without " + left_out, opened);
  // The session's photo comes back with its landmarks (no detection); a photo that is gone is a
  // notice, not a reason to refuse the session.
  if (!photo) {
    if (s.photo.loaded()) close_photo(s);
    return;
  }
  try {
    open_session_photo(s, *photo);
  } catch (const std::exception& e) {
    close_photo(s);
    const std::string no_photo = "its reference photo (" + std::string(e.what()) + ")";
    report_error(s, path + ": opened without " + (left_out.empty() ? no_photo : left_out + "; " + no_photo), opened);
  }
}

std::string claim_autosave_path(const std::string& requested) {
  const std::filesystem::path p(requested);
  for (int n = 1; n <= 99; ++n) {
    const std::string path =
        n == 1 ? requested : (p.parent_path() / (p.stem().string() + "-" + std::to_string(n) + p.extension().string())).string();
    const int fd = ::open((path + ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return requested;  // cannot lock here: behave as before rather than refuse to run
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return path;  // fd stays open: the claim lasts the process
    ::close(fd);
  }
  throw IoError(requested + ": 99 studio instances hold autosave files here");
}

json state_json(const AppState& s) {
  json j = session_json(s);
  j["format"] = "mien-studio-state";
  j["selection"] = s.selection;
  json pts = json::array();
  for (int i = 0; i < s.db->num_points(); ++i) {
    const Eigen::Vector2d p = point_on_screen(s, i);
    pts.push_back({p.x(), p.y()});
  }
  j["portrait_screen"] = pts;
  j["undo_depth"] = s.undo_stack.size();
  j["redo_depth"] = s.redo_stack.size();
  json rects = json::object();
  for (const auto& [k, r] : s.widgets) rects[k] = rect_json(r);
  j["widgets"] = rects;
  j["faces_rect"] = rect_json(s.faces_rect);
  if (s.photo.loaded())
    j["photo"].update({{"width", s.photo.image.width}, {"height", s.photo.image.height},
                       {"reprojection", s.photo.fit.reprojection}, {"texture", s.photo.texture != 0}});
  if (photo_job_running(s)) j["photo_job"] = photo_job_path(s);
  // Where a few landmarks of each face appear on screen: the tests aim their pixel checks there.
  const std::vector<std::pair<std::string, std::string>> marks = {
      {"mouth_left", "lip_outer_corner_left"}, {"mouth_right", "lip_outer_corner_right"},
      {"lip_upper", "lip_outer_upper_4"},      {"lip_lower", "lip_outer_lower_3"},
      {"brow_left", "brow_left_upper_1"},      {"nose_tip", "nose_bridge_3"}};
  json faces = json::array();
  for (size_t f = 0; f < s.poser->faces().size(); ++f) {
    json fj = {{"viewport", rect_json(face_viewport(s, static_cast<int>(f)))}};
    const Face& face = s.poser->faces()[f];
    for (const auto& [key, point] : marks)
      if (const auto found = s.db->portrait_layout.index_of(point)) {
        const size_t li = static_cast<size_t>(*found);
        const LayoutPoint& lp = s.db->portrait_layout.points[li];
        // A character's point is where its rig placed it, not the kit's vertex id.
        const Eigen::Vector2d p =
            kit_topology(s, static_cast<int>(f)) || face.rig->portrait.size() <= li
                ? face_vertex_on_screen(s, static_cast<int>(f), kit_topology(s, static_cast<int>(f)) ? lp.vertex : -1)
                : face_point_on_screen(s, static_cast<int>(f), face.rig->portrait[li].on(face.posed).transpose());
        fj[key] = {p.x(), p.y()};
      }
    faces.push_back(fj);
  }
  j["faces_screen"] = faces;
  j["characters"] = characters_json(s);
  const Match& m = s.status.match;
  json frames = json::array();
  for (size_t k = 0; k < m.frames.size(); ++k) {
    const int r = m.frames[k];
    frames.push_back({{"row", r},
                      {"take", s.db->frames.take_names[s.db->frames.take[r]]},
                      {"frame", s.db->frames.frame[r]},
                      {"weight", m.weights[k]},
                      {"distance", m.distances[k]}});
  }
  j["query"] = {{"query_ms", s.status.query_ms}, {"update_ms", s.status.update_ms},
                {"propagate_ms", s.status.propagate_ms}, {"outline_ms", s.status.outline_ms}, {"frames", frames},
                {"distance_to_data_cm", m.distance_to_data}, {"far", m.far},
                {"far_warning", far_warning(s)}, {"own_distance_mm", s.status.own_distance_mm}};
  // The default face's solved weights by ARKit name: what tests and scripts check poses by.
  j["arkit_weights"] = arkit_weights(s);
  j["pose_version"] = s.pose_version;
  j["timeline"] = timeline_state_json(s);
  j["error"] = s.error.empty() ? s.last_error : s.error;  // the last error, dismissed or printed (--script) too
  j["error_outcome"] = j["error"].get_ref<const std::string&>().empty() ? "" : error_outcome_text(s);
  j["notice"] = s.notice;  // the last notice, shown or gone (as "error" keeps the last error)
  j["notice_shown"] = !shown_notice(s).empty();
  return j;
}

void refuse_unwritable_output(const std::string& option, const std::string& path, bool folder) {
  namespace fs = std::filesystem;
  if (path.empty()) return;
  std::error_code ec;
  const fs::path p(path);
  if (folder && fs::exists(p, ec) && !fs::is_directory(p, ec))
    throw InvalidInput(option + " " + path + ": is a file, not a folder");
  if (!folder && fs::is_directory(p, ec)) throw InvalidInput(option + " " + path + ": is a folder, not a file");
  fs::path up = folder ? p : p.parent_path();
  while (!up.empty() && !fs::exists(up, ec)) up = up.parent_path();
  if (up.empty()) up = ".";
  if (!fs::is_directory(up, ec)) throw InvalidInput(option + " " + path + ": " + up.string() + " is not a folder");
  if (::access(up.c_str(), W_OK | X_OK) != 0) throw InvalidInput(option + " " + path + ": cannot write in " + up.string());
}

}  // namespace mien::studio
