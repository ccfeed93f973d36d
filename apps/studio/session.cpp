#include "session.h"

#include <cmath>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien::studio {

using nlohmann::json;

namespace {

json rect_json(const Rect& r) { return {r.x, r.y, r.w, r.h}; }

json toggles_json(const Toggles& t) {
  return {{"propagation", t.propagation},       {"symmetric", t.symmetric},
          {"show_neighbors", t.show_neighbors}, {"wireframe", t.wireframe},
          {"show_markers", t.show_markers},     {"outline", t.outline},
          {"deformer", t.marker_deformer ? "markers" : "blendshapes"},
          {"solver", t.paper_solver ? "paper" : "refine"}};
}

double number(const json& v, const std::string& name, const std::string& what) {
  if (!v.is_number()) throw InvalidInput(name + ": " + what + " is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InvalidInput(name + ": " + what + " is not finite");
  return d;
}

bool flag(const json& t, const char* key, bool dflt, const std::string& name) {
  if (!t.contains(key)) return dflt;
  if (!t[key].is_boolean()) throw InvalidInput(name + ": toggles." + key + " is not true/false");
  return t[key].get<bool>();
}

}  // namespace

json session_json(const AppState& s) {
  json faces = json::array();
  for (const FaceSpec& f : s.doc.faces) faces.push_back({{"name", f.name}, {"identity", f.identity}});
  const Camera& c = s.camera;
  return {{"format", "mien-studio-session"},
          {"version", 1},
          {"portrait", std::vector<double>(s.doc.portrait.data(), s.doc.portrait.data() + s.doc.portrait.size())},
          {"faces", faces},
          {"toggles", toggles_json(s.doc.toggles)},
          {"camera",
           {{"target", {c.target.x(), c.target.y(), c.target.z()}},
            {"yaw", c.yaw},
            {"pitch", c.pitch},
            {"distance", c.distance}}}};
}

Document parse_session(const json& j, const AppState& s, const std::string& name, Camera* camera) {
  if (!j.is_object() || j.value("format", "") != "mien-studio-session")
    throw InvalidInput(name + ": not a mien-studio session (no \"format\": \"mien-studio-session\")");
  if (j.value("version", 0) != 1) throw InvalidInput(name + ": unsupported session version");
  Document d;
  if (!j.contains("portrait") || !j["portrait"].is_array()) throw InvalidInput(name + ": no \"portrait\" array");
  const json& p = j["portrait"];
  if (static_cast<int>(p.size()) != 2 * s.db->num_points())
    throw InvalidInput(name + ": portrait has " + std::to_string(p.size()) + " numbers, the database needs " +
                       std::to_string(2 * s.db->num_points()));
  d.portrait.resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) d.portrait(i) = number(p[i], name, "portrait[" + std::to_string(i) + "]");
  if (!j.contains("faces") || !j["faces"].is_array() || j["faces"].empty())
    throw InvalidInput(name + ": \"faces\" must be a non-empty array");
  for (const json& f : j["faces"]) {
    if (!f.is_object() || !f.contains("name") || !f["name"].is_string())
      throw InvalidInput(name + ": a face without a \"name\"");
    FaceSpec spec{f["name"].get<std::string>(), {}};
    if (f.contains("identity")) {
      if (!f["identity"].is_array()) throw InvalidInput(name + ": face '" + spec.name + "': identity is not an array");
      for (const json& c : f["identity"]) spec.identity.push_back(number(c, name, "face '" + spec.name + "' identity"));
      if (static_cast<int>(spec.identity.size()) > s.kit->num_identities())
        throw InvalidInput(name + ": face '" + spec.name + "' has " + std::to_string(spec.identity.size()) +
                           " identity coefficients, the face kit " + std::to_string(s.kit->num_identities()));
    }
    d.faces.push_back(spec);
  }
  if (j.contains("toggles")) {
    const json& t = j["toggles"];
    if (!t.is_object()) throw InvalidInput(name + ": \"toggles\" is not an object");
    d.toggles.propagation = flag(t, "propagation", true, name);
    d.toggles.symmetric = flag(t, "symmetric", false, name);
    d.toggles.show_neighbors = flag(t, "show_neighbors", false, name);
    d.toggles.wireframe = flag(t, "wireframe", false, name);
    d.toggles.show_markers = flag(t, "show_markers", false, name);
    d.toggles.outline = flag(t, "outline", true, name);
    const std::string def = t.value("deformer", "blendshapes");
    if (def != "blendshapes" && def != "markers")
      throw InvalidInput(name + ": toggles.deformer must be \"blendshapes\" or \"markers\"");
    d.toggles.marker_deformer = def == "markers";
    const std::string sol = t.value("solver", "refine");
    if (sol != "refine" && sol != "paper") throw InvalidInput(name + ": toggles.solver must be \"refine\" or \"paper\"");
    d.toggles.paper_solver = sol == "paper";
  }
  if (camera && j.contains("camera") && j["camera"].is_object()) {
    const json& c = j["camera"];
    Camera cam = *camera;
    if (c.contains("target") && c["target"].is_array() && c["target"].size() == 3)
      for (int k = 0; k < 3; ++k) cam.target(k) = static_cast<float>(number(c["target"][k], name, "camera.target"));
    if (c.contains("yaw")) cam.yaw = static_cast<float>(number(c["yaw"], name, "camera.yaw"));
    if (c.contains("pitch")) cam.pitch = static_cast<float>(number(c["pitch"], name, "camera.pitch"));
    if (c.contains("distance")) cam.distance = static_cast<float>(number(c["distance"], name, "camera.distance"));
    if (!(cam.distance > 0)) throw InvalidInput(name + ": camera.distance must be > 0");
    *camera = cam;
  }
  return d;
}

void save_session(const AppState& s, const std::string& path) {
  write_file_atomic(path, session_json(s).dump(1) + "\n");
}

void open_session(AppState& s, const std::string& path) {
  const std::string text = read_file(path);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InvalidInput(path + ": not JSON (" + std::string(e.what()) + ")");
  }
  Camera cam = s.camera;
  const Document d = parse_session(j, s, path, &cam);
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
  s.session_path = path;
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
  // Where a few landmarks of each face appear on screen: the tests aim their pixel checks there.
  const std::vector<std::pair<std::string, std::string>> marks = {
      {"mouth_left", "lip_outer_corner_left"}, {"mouth_right", "lip_outer_corner_right"},
      {"lip_upper", "lip_outer_upper_4"},      {"lip_lower", "lip_outer_lower_3"},
      {"brow_left", "brow_left_upper_1"},      {"nose_tip", "nose_bridge_3"}};
  json faces = json::array();
  for (size_t f = 0; f < s.poser->faces().size(); ++f) {
    json fj = {{"viewport", rect_json(face_viewport(s, static_cast<int>(f)))}};
    for (const auto& [key, point] : marks)
      for (const auto& lp : s.db->portrait_layout.points)
        if (lp.name == point) {
          const Eigen::Vector2d p = face_vertex_on_screen(s, static_cast<int>(f), lp.vertex);
          fj[key] = {p.x(), p.y()};
        }
    faces.push_back(fj);
  }
  j["faces_screen"] = faces;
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
                {"distance_to_data_cm", m.distance_to_data}, {"far", m.far}};
  j["pose_version"] = s.pose_version;
  j["error"] = s.error;
  return j;
}

}  // namespace mien::studio
