// Reading a session document: every field checked (type, size, range) before it is used, so a
// hand-edited or hostile file gives one error naming it, never a crash or a hang.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

#include "mien/core/errors.h"
#include "session.h"
#include "timeline.h"

namespace mien::studio {

using nlohmann::json;

namespace {

double number(const json& v, const std::string& name, const std::string& what, double limit) {
  if (!v.is_number()) throw InvalidInput(name + ": " + what + " is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InvalidInput(name + ": " + what + " is not finite");
  // Checked before narrowing to float (1e300 would become inf, be saved as null, and the saved
  // session could not be opened again).
  if (std::abs(d) > limit) {
    char buf[96];
    std::snprintf(buf, sizeof buf, " = %g is out of range (|x| <= %g)", d, limit);
    throw InvalidInput(name + ": " + what + buf);
  }
  return d;
}

// Sane maxima for the numbers of a session: cm for positions, radians for angles.
constexpr double kMaxCoordinate = 1e4, kMaxAngle = 1e3, kMaxDistance = 1e5, kMaxIdentity = 1e3;

bool flag(const json& t, const char* key, bool dflt, const std::string& name) {
  if (!t.contains(key)) return dflt;
  if (!t[key].is_boolean()) throw InvalidInput(name + ": toggles." + key + " is not true/false");
  return t[key].get<bool>();
}

// j[key] as [[point, x, y], ...] (cm), or nothing when the key is absent.
std::vector<std::pair<int, Eigen::Vector2d>> points_at(const json& j, const char* key, const std::string& name,
                                                      int num_points) {
  std::vector<std::pair<int, Eigen::Vector2d>> out;
  if (!j.contains(key)) return out;
  const json& r = j[key];
  if (!r.is_array()) throw InvalidInput(name + ": \"" + key + "\" is not an array");
  for (size_t i = 0; i < r.size(); ++i) {
    const json& v = r[i];
    const std::string at = name + ": " + key + "[" + std::to_string(i) + "]";
    if (!v.is_array() || v.size() != 3 || !v[0].is_number_integer() || !v[1].is_number() || !v[2].is_number())
      throw InvalidInput(at + " is not [point, x, y]");
    const int64_t p = v[0].get<int64_t>();
    if (p < 0 || p >= num_points)
      throw InvalidInput(at + ": " + std::to_string(p) + " is not a point index in [0, " + std::to_string(num_points) + ")");
    const Eigen::Vector2d xy(v[1].get<double>(), v[2].get<double>());
    if (!xy.allFinite()) throw InvalidInput(at + ": the position is not finite");
    out.emplace_back(static_cast<int>(p), xy);
  }
  return out;
}

// "held": [{"region", "at": [x, y, …] (cm), "weights": […]}, …] (Document::held); the region's
// name and the sizes are checked against the layout and the kit by the AppState form.
std::vector<HeldRegion> held_regions(const json& j, const std::string& name) {
  if (!j.is_array()) throw InvalidInput(name + ": \"held\" is not an array");
  if (j.size() > 64) throw InvalidInput(name + ": \"held\" has " + std::to_string(j.size()) + " regions");
  std::vector<HeldRegion> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const json& h = j[i];
    const std::string where = name + ": held[" + std::to_string(i) + "]";
    if (!h.is_object() || !h.contains("region") || !h["region"].is_string() ||
        h["region"].get_ref<const std::string&>().size() > 200)
      throw InvalidInput(where + " has no \"region\" name");
    HeldRegion r;
    r.region = h["region"].get<std::string>();
    auto numbers = [&](const char* key, double lo, double hi) {
      if (!h.contains(key) || !h[key].is_array() || h[key].size() > 4096)
        throw InvalidInput(where + ": \"" + key + "\" is not an array of numbers");
      Eigen::VectorXd v(static_cast<Eigen::Index>(h[key].size()));
      for (size_t k = 0; k < h[key].size(); ++k) {
        const std::string what = "held[" + std::to_string(i) + "]." + key + "[" + std::to_string(k) + "]";
        const double d = number(h[key][k], name, what, std::numeric_limits<double>::max());  // a number, finite
        if (d < lo || d > hi) {
          char buf[96];
          std::snprintf(buf, sizeof buf, " = %.9g is out of range [%g, %g]", d, lo, hi);
          throw InvalidInput(name + ": " + what + buf);
        }
        v(static_cast<Eigen::Index>(k)) = d;
      }
      return v;
    };
    r.at = numbers("at", -kMaxCoordinate, kMaxCoordinate).transpose();
    // The face held is a solve's: the kit's weights, in the solver's [0, 1] bounds as a timeline
    // key's (check_keys). 1e3 was accepted, and held the face at a weight no solve can reach.
    r.weights = numbers("weights", 0.0, 1.0);
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

namespace {
Document parse_session_checked(const json& j, int num_points, int num_identities, const std::string& name, Camera* camera) {
  if (!j.is_object() || !j.contains("format") || j["format"] != "mien-studio-session")
    throw InvalidInput(name + ": not a mien-studio session (no \"format\": \"mien-studio-session\")");
  if (!j.contains("version") || j["version"] != 1) throw InvalidInput(name + ": unsupported session version (this mien reads 1)");
  Document d;
  if (!j.contains("portrait") || !j["portrait"].is_array()) throw InvalidInput(name + ": no \"portrait\" array");
  const json& p = j["portrait"];
  if (static_cast<int>(p.size()) != 2 * num_points)
    throw InvalidInput(name + ": portrait has " + std::to_string(p.size()) + " numbers, the database needs " +
                       std::to_string(2 * num_points));
  d.portrait.resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) d.portrait(i) = number(p[i], name, "portrait[" + std::to_string(i) + "]", kMaxCoordinate);
  if (!j.contains("faces") || !j["faces"].is_array() || j["faces"].empty())
    throw InvalidInput(name + ": \"faces\" must be a non-empty array");
  if (j["faces"].size() > static_cast<size_t>(kMaxSessionFaces))
    throw InvalidInput(name + ": " + std::to_string(j["faces"].size()) + " faces, a session holds at most " +
                       std::to_string(kMaxSessionFaces));
  for (const json& f : j["faces"]) {
    if (!f.is_object() || !f.contains("name") || !f["name"].is_string())
      throw InvalidInput(name + ": a face without a \"name\"");
    if (f["name"].get_ref<const std::string&>().size() > 200) throw InvalidInput(name + ": a face name longer than 200 characters");
    FaceSpec spec{f["name"].get<std::string>(), {}};
    if (f.contains("identity")) {
      if (!f["identity"].is_array()) throw InvalidInput(name + ": face '" + spec.name + "': identity is not an array");
      for (const json& c : f["identity"]) {
        if (spec.identity.size() >= static_cast<size_t>(num_identities))
          throw InvalidInput(name + ": face '" + printable(spec.name) + "' has " + std::to_string(f["identity"].size()) +
                             " identity coefficients, the face kit " + std::to_string(num_identities));
        spec.identity.push_back(number(c, name, "face '" + printable(spec.name) + "' identity", kMaxIdentity));
      }
      if (static_cast<int>(spec.identity.size()) > num_identities)
        throw InvalidInput(name + ": face '" + spec.name + "' has " + std::to_string(spec.identity.size()) +
                           " identity coefficients, the face kit " + std::to_string(num_identities));
    }
    if (f.contains("character")) {  // a character face: the mesh file it was rigged from
      if (!f["character"].is_string() || f["character"].get_ref<const std::string&>().empty() ||
          f["character"].get_ref<const std::string&>().size() > 4096)
        throw InvalidInput(name + ": face '" + printable(spec.name) + "': character is not a file path");
      if (!spec.identity.empty())
        throw InvalidInput(name + ": face '" + printable(spec.name) + "' has both a character and identity coefficients");
      spec.character = f["character"].get<std::string>();
    }
    d.faces.push_back(spec);
  }
  if (j.contains("toggles")) {
    const json& t = j["toggles"];
    if (!t.is_object()) throw InvalidInput(name + ": \"toggles\" is not an object");
    d.toggles.propagation = flag(t, "propagation", true, name);
    if (t.contains("propagation_scope")) {  // optional: older sessions propagate in the default scope
      const json& sc = t["propagation_scope"];
      try {
        if (!sc.is_string()) throw InvalidInput("not a string (region, half or face)");
        d.toggles.propagation_scope = parse_scope(sc.get<std::string>());
      } catch (const InvalidInput& e) {
        throw InvalidInput(name + ": toggles.propagation_scope: " + e.what());
      }
    }
    d.toggles.propagation_similar = flag(t, "propagation_similar", Toggles{}.propagation_similar, name);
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
    d.toggles.hold_pinned = flag(t, "hold_pinned", Toggles{}.hold_pinned, name);
  }
  if (j.contains("pinned")) {  // optional: sessions before pins have none
    const json& pn = j["pinned"];
    if (!pn.is_array()) throw InvalidInput(name + ": \"pinned\" is not an array");
    for (size_t i = 0; i < pn.size(); ++i) {
      const json& v = pn[i];
      if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() >= num_points)
        throw InvalidInput(name + ": pinned[" + std::to_string(i) + "] is not a point index in [0, " +
                           std::to_string(num_points) + ")");
      d.pinned.push_back(static_cast<int>(v.get<int64_t>()));
    }
    std::sort(d.pinned.begin(), d.pinned.end());
    d.pinned.erase(std::unique(d.pinned.begin(), d.pinned.end()), d.pinned.end());
  }
  // Optional: sessions before them have none (a reopened old session poses as a fresh solve).
  d.released = points_at(j, "released", name, num_points);
  d.predicted = points_at(j, "predicted", name, num_points);
  if (j.contains("held")) d.held = held_regions(j["held"], name);
  if (j.contains("camera")) {
    const json& c = j["camera"];
    if (!c.is_object()) throw InvalidInput(name + ": \"camera\" is not an object");
    Camera cam = camera ? *camera : Camera{};
    if (c.contains("target")) {
      if (!c["target"].is_array() || c["target"].size() != 3)
        throw InvalidInput(name + ": camera.target must be an array of 3 numbers");
      for (int k = 0; k < 3; ++k) cam.target(k) = static_cast<float>(number(c["target"][k], name, "camera.target", kMaxCoordinate));
    }
    if (c.contains("yaw")) cam.yaw = static_cast<float>(number(c["yaw"], name, "camera.yaw", kMaxAngle));
    if (c.contains("pitch")) cam.pitch = static_cast<float>(number(c["pitch"], name, "camera.pitch", kMaxAngle));
    if (c.contains("distance")) cam.distance = static_cast<float>(number(c["distance"], name, "camera.distance", kMaxDistance));
    if (!(cam.distance > 0)) throw InvalidInput(name + ": camera.distance must be > 0");
    if (camera) *camera = cam;
  }
  if (j.contains("animation")) d.animation = parse_animation(j["animation"], num_points, 0, name);
  return d;
}
}  // namespace

// ---- the reference photo (declared in photo_panel.h) -----------------------------------------

SessionPhoto parse_session_photo(const json& j, const std::string& name) {
  if (!j.is_object()) throw InvalidInput(name + ": \"photo\" is not an object");
  SessionPhoto sp;
  if (!j.contains("path") || !j["path"].is_string() || j["path"].get_ref<const std::string&>().empty() ||
      j["path"].get_ref<const std::string&>().size() > 4096)
    throw InvalidInput(name + ": photo.path is not a file path");
  sp.path = j["path"].get<std::string>();
  auto points = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_array() || j[key].size() != 136)
      throw InvalidInput(name + ": photo." + key + " must be 136 numbers (68 points x, y in pixels)");
    Eigen::MatrixXd m(68, 2);
    for (int i = 0; i < 136; ++i)  // pixels of an image stb accepts (decode_image caps a side at 65535)
      m(i / 2, i % 2) = number(j[key][static_cast<size_t>(i)], name, "photo." + std::string(key) + "[" + std::to_string(i) + "]", 1e6);
    return m;
  };
  sp.landmarks = points("landmarks");
  sp.detected = j.contains("detected") ? points("detected") : sp.landmarks;
  if (j.contains("placed")) {
    if (!j["placed"].is_array() || j["placed"].size() > 68) throw InvalidInput(name + ": photo.placed is not a list of landmarks");
    for (const json& v : j["placed"]) {
      if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() >= 68)
        throw InvalidInput(name + ": photo.placed holds something that is not a landmark id in [0, 68)");
      sp.placed.push_back(static_cast<int>(v.get<long long>()));
    }
    std::sort(sp.placed.begin(), sp.placed.end());
    sp.placed.erase(std::unique(sp.placed.begin(), sp.placed.end()), sp.placed.end());
  }
  if (j.contains("opacity")) {
    const double o = number(j["opacity"], name, "photo.opacity", 1);
    if (o < 0) throw InvalidInput(name + ": photo.opacity must be in [0, 1]");
    sp.opacity = static_cast<float>(o);
  }
  if (j.contains("show")) {
    if (!j["show"].is_boolean()) throw InvalidInput(name + ": photo.show is not true/false");
    sp.show = j["show"].get<bool>();
  }
  return sp;
}

// ---- the timeline's keys (declared in timeline.h) ---------------------------------------------

Animation parse_animation(const json& j, int num_points, int num_weights, const std::string& name) {
  if (!j.is_object()) throw InvalidInput(name + ": \"animation\" is not an object");
  Animation a;
  if (j.contains("fps")) {
    if (!j["fps"].is_number()) throw InvalidInput(name + ": animation.fps is not a number");
    a.fps = j["fps"].get<double>();
    if (std::find(std::begin(kTimelineRates), std::end(kTimelineRates), a.fps) == std::end(kTimelineRates))
      throw InvalidInput(name + ": animation.fps must be 24, 30 or 60");
  }
  if (!j.contains("keys")) return a;
  if (!j["keys"].is_array()) throw InvalidInput(name + ": animation.keys is not an array");
  // A timeline of a day at 60 fps is far past a real one and bounds the work before parsing.
  constexpr size_t kMaxKeys = 60 * 60 * 60 * 24;
  if (j["keys"].size() > kMaxKeys) throw InvalidInput(name + ": animation has more than " + std::to_string(kMaxKeys) + " keys");
  for (size_t i = 0; i < j["keys"].size(); ++i) {
    const json& kj = j["keys"][i];
    const std::string where = name + ": animation key " + std::to_string(i);
    if (!kj.is_object()) throw InvalidInput(where + " is not an object");
    Key k;
    if (!kj.contains("time") || !kj["time"].is_number()) throw InvalidInput(where + ": needs a number \"time\"");
    k.time = kj["time"].get<double>();
    if (kj.contains("interp")) {
      if (!kj["interp"].is_string()) throw InvalidInput(where + ": interp is not a string");
      try {
        k.interp = parse_interp(kj["interp"].get<std::string>());
      } catch (const InvalidInput& e) {
        throw InvalidInput(where + ": " + e.what());
      }
    }
    if (!kj.contains("weights") || !kj["weights"].is_array()) throw InvalidInput(where + ": needs a \"weights\" array");
    const json& w = kj["weights"];
    if (num_weights > 0 && static_cast<int>(w.size()) != num_weights)
      throw InvalidInput(where + ": " + std::to_string(w.size()) + " weights, the face kit has " + std::to_string(num_weights));
    if (w.size() > 4096) throw InvalidInput(where + ": " + std::to_string(w.size()) + " weights");
    k.weights.resize(static_cast<Eigen::Index>(w.size()));
    for (size_t d = 0; d < w.size(); ++d) {
      if (!w[d].is_number()) throw InvalidInput(where + ": weight " + std::to_string(d) + " is not a number");
      k.weights(static_cast<Eigen::Index>(d)) = w[d].get<double>();
    }
    if (kj.contains("portrait")) {
      const json& p = kj["portrait"];
      if (!p.is_array()) throw InvalidInput(where + ": portrait is not an array");
      if (num_points > 0 && static_cast<int>(p.size()) != 2 * num_points)
        throw InvalidInput(where + ": portrait has " + std::to_string(p.size()) + " numbers, the database needs " +
                           std::to_string(2 * num_points));
      if (p.size() > 1u << 16) throw InvalidInput(where + ": portrait has " + std::to_string(p.size()) + " numbers");
      k.portrait.resize(static_cast<Eigen::Index>(p.size()));
      for (size_t d = 0; d < p.size(); ++d) {
        if (!p[d].is_number()) throw InvalidInput(where + ": portrait value " + std::to_string(d) + " is not a number");
        const double v = p[d].get<double>();
        if (!std::isfinite(v) || std::abs(v) > 1e4) throw InvalidInput(where + ": portrait value " + std::to_string(d) + " is out of range");
        k.portrait(static_cast<Eigen::Index>(d)) = v;
      }
    }
    if (kj.contains("pins")) {
      const json& p = kj["pins"];
      if (!p.is_array()) throw InvalidInput(where + ": pins is not an array");
      for (const json& v : p) {
        if (!v.is_number_integer()) throw InvalidInput(where + ": a pin is not an integer");
        const long long pin = v.get<long long>();
        if (pin < 0 || (num_points > 0 && pin >= num_points) || pin > (1 << 16))
          throw InvalidInput(where + ": pin " + std::to_string(pin) + " is not a portrait point");
        k.pins.push_back(static_cast<int>(pin));
      }
      std::sort(k.pins.begin(), k.pins.end());
      k.pins.erase(std::unique(k.pins.begin(), k.pins.end()), k.pins.end());
    }
    a.keys.push_back(std::move(k));
  }
  try {
    if (!a.keys.empty()) check_keys(a.keys, 0.0, 1.0);
  } catch (const InvalidInput& e) {
    throw InvalidInput(name + ": animation " + e.what());
  }
  return a;
}

Document parse_session(const json& j, int num_points, int num_identities, const std::string& name, Camera* camera) {
  try {
    return parse_session_checked(j, num_points, num_identities, name, camera);
  } catch (const json::exception& e) {  // a type the checks above did not expect: still the file's fault
    throw InvalidInput(name + ": not a valid session (" + e.what() + ")");
  }
}

}  // namespace mien::studio
