// The script format: JSON events parsed and checked (kinds, types, ranges) into ScriptEvents.
#include "script.h"

#include <GLFW/glfw3.h>  // key codes only: nothing here calls GLFW

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>

#include "mien/io/json_error.h"
#include "mien/core/errors.h"

namespace mien::studio {

using nlohmann::json;

void parse_key(const std::string& chord, int& key, int& mods) {
  static const std::map<std::string, int> named = {
      {"escape", GLFW_KEY_ESCAPE},        {"enter", GLFW_KEY_ENTER},         {"tab", GLFW_KEY_TAB},
      {"backspace", GLFW_KEY_BACKSPACE},  {"delete", GLFW_KEY_DELETE},       {"space", GLFW_KEY_SPACE},
      {"left", GLFW_KEY_LEFT},            {"right", GLFW_KEY_RIGHT},         {"up", GLFW_KEY_UP},
      {"down", GLFW_KEY_DOWN},            {"home", GLFW_KEY_HOME},           {"end", GLFW_KEY_END},
      {"left_shift", GLFW_KEY_LEFT_SHIFT}, {"left_control", GLFW_KEY_LEFT_CONTROL},
      {"left_ctrl", GLFW_KEY_LEFT_CONTROL}, {"left_alt", GLFW_KEY_LEFT_ALT}};
  key = 0;
  mods = 0;
  std::string s = chord;
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  size_t p = 0;
  while (true) {
    const size_t plus = s.find('+', p);
    const std::string part = s.substr(p, plus == std::string::npos ? std::string::npos : plus - p);
    if (plus == std::string::npos) {
      if (part.size() == 1 && std::isalnum(static_cast<unsigned char>(part[0])))
        key = std::toupper(static_cast<unsigned char>(part[0]));  // GLFW letter and digit codes are ASCII
      else if (part.size() >= 2 && part[0] == 'f' && std::all_of(part.begin() + 1, part.end(), ::isdigit))
        key = GLFW_KEY_F1 + std::stoi(part.substr(1)) - 1;
      else if (auto it = named.find(part); it != named.end())
        key = it->second;
      else
        throw InvalidInput("unknown key '" + part + "' in '" + chord + "'");
      return;
    }
    if (part == "ctrl" || part == "control") mods |= GLFW_MOD_CONTROL;
    else if (part == "shift") mods |= GLFW_MOD_SHIFT;
    else if (part == "alt") mods |= GLFW_MOD_ALT;
    else throw InvalidInput("unknown modifier '" + part + "' in '" + chord + "'");
    p = plus + 1;
  }
}

namespace {

int button_of(const json& v, const std::string& where) {
  if (v.is_number_integer() && v.get<int64_t>() >= 0 && v.get<int64_t>() <= 2) return static_cast<int>(v.get<int64_t>());
  if (v.is_string()) {
    const std::string b = v.get<std::string>();
    if (b == "left") return 0;
    if (b == "right") return 1;
    if (b == "middle") return 2;
  }
  throw InvalidInput(where + ": mouse button must be 0/1/2 or left/right/middle");
}

// An integer in [lo, hi], checked in 64 bits before narrowing (4294967296 must not read as 0).
int int_in(const json& v, int64_t lo, int64_t hi, const std::string& where, const char* what) {
  if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi ||
      (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(hi)))
    throw InvalidInput(where + ": " + what + " must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(v.get<int64_t>());
}

double num(const json& v, const std::string& where) {
  if (!v.is_number()) throw InvalidInput(where + ": expected a number");
  return v.get<double>();
}

std::string str(const json& v, const std::string& where) {
  if (!v.is_string()) throw InvalidInput(where + ": expected a string");
  return v.get<std::string>();
}

ScriptTarget target_of(const json& v, const std::string& where) {
  ScriptTarget t;
  if (v.is_array() && v.size() == 2) {
    t.x = num(v[0], where);
    t.y = num(v[1], where);
    return t;
  }
  if (!v.is_object()) throw InvalidInput(where + ": mouse_move takes [x, y] or {\"widget\"|\"point\": …}");
  if (v.contains("widget")) {
    t.kind = ScriptTarget::Widget;
    t.widget = str(v["widget"], where);
    t.x = v.contains("fx") ? num(v["fx"], where) : 0.5;
    t.y = v.contains("fy") ? num(v["fy"], where) : 0.5;
  } else if (v.contains("point")) {
    t.kind = ScriptTarget::Point;
    t.point = int_in(v["point"], 0, 1 << 20, where, "point");
    t.x = v.contains("dx") ? num(v["dx"], where) : 0;
    t.y = v.contains("dy") ? num(v["dy"], where) : 0;
  } else {
    throw InvalidInput(where + ": mouse_move object needs \"widget\" or \"point\"");
  }
  return t;
}

}  // namespace

std::vector<ScriptEvent> parse_script(const std::string& text, const std::string& name) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range.406 for 1e400
    throw InvalidInput(name + ": not JSON (" + json_error_text(e.what()) + ")");
  }
  if (j.is_object() && j.contains("events")) j = j["events"];
  if (!j.is_array()) throw InvalidInput(name + ": a script is a JSON array of events (or {\"events\": [...]})");
  std::vector<ScriptEvent> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string where = name + ": event " + std::to_string(i);
    const json& e = j[i];
    if (!e.is_object()) throw InvalidInput(where + ": not an object");
    ScriptEvent ev{};
    int keys = 0;
    for (const auto& [k, v] : e.items()) {
      if (k == "comment") continue;
      ++keys;
      if (k == "mouse_move") {
        ev.type = ScriptEvent::MouseMove;
        ev.target = target_of(v, where);
      } else if (k == "mouse_move_rel") {
        ev.type = ScriptEvent::MouseMove;
        ev.target = target_of(v, where);
        ev.target.kind = ScriptTarget::Relative;
      } else if (k == "mouse_down" || k == "mouse_up") {
        ev.type = k == "mouse_down" ? ScriptEvent::MouseDown : ScriptEvent::MouseUp;
        ev.button = button_of(v, where);
      } else if (k == "mouse_down_at") {
        ev.type = ScriptEvent::MouseDownAt;
        ev.target = target_of(v, where);
      } else if (k == "key" || k == "key_down" || k == "key_up" || k == "key_tap") {
        ev.type = k == "key"        ? ScriptEvent::Key
                  : k == "key_down" ? ScriptEvent::KeyDown
                  : k == "key_up"   ? ScriptEvent::KeyUp
                                    : ScriptEvent::KeyTap;
        try {
          parse_key(str(v, where), ev.key, ev.mods);
        } catch (const InvalidInput& err) {
          throw InvalidInput(where + ": " + err.what());
        }
      } else if (k == "wheel") {
        ev.type = ScriptEvent::Wheel;
        ev.amount = num(v, where);
      } else if (k == "text" || k == "drop" || k == "screenshot" || k == "save_state") {
        ev.type = k == "text"         ? ScriptEvent::Text
                  : k == "drop"       ? ScriptEvent::Drop
                  : k == "screenshot" ? ScriptEvent::Screenshot
                                      : ScriptEvent::SaveState;
        ev.text = str(v, where);
        if (ev.text.empty()) throw InvalidInput(where + ": " + k + " needs a non-empty string");
      } else if (k == "wait_frames") {
        ev.type = ScriptEvent::WaitFrames;
        ev.frames = int_in(v, 0, 1000000, where, "wait_frames");
      } else if (k == "wait_jobs") {  // seconds at most: until every background job (fits, photos) is done
        ev.type = ScriptEvent::WaitJobs;
        ev.frames = int_in(v, 1, 3600, where, "wait_jobs");
      } else if (k == "wait_seconds") {  // frames keep coming (playback on the wall clock) for that long
        ev.type = ScriptEvent::WaitSeconds;
        ev.frames = int_in(v, 1, 3600, where, "wait_seconds");
      } else {
        throw InvalidInput(where + ": unknown event '" + k + "'");
      }
    }
    if (keys != 1) throw InvalidInput(where + ": an event has exactly one kind (besides \"comment\")");
    out.push_back(ev);
  }
  return out;
}

}  // namespace mien::studio
