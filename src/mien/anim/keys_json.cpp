// KEYS.json (mien animate --keys): keys of ARKit weights or portraits on a timeline.
#include "mien/io/json_error.h"
#include "mien/anim/keys_json.h"

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "mien/anim/export.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"  // arkit_names

namespace mien {
namespace {

using json = nlohmann::json;

// JSON has no NaN or Infinity, but hand-written and exported files carry them: quote them so
// the key that holds one can be named instead of failing the whole parse.
std::string quote_non_finite(const std::string& text) {
  std::string out;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) out += text[++i];
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    bool replaced = false;
    for (const char* tok : {"-Infinity", "Infinity", "-NaN", "NaN", "nan", "-nan", "inf", "-inf"})
      if (text.compare(i, strlen(tok), tok) == 0) {
        out += std::string("\"") + tok + "\"";
        i += strlen(tok) - 1;
        replaced = true;
        break;
      }
    if (!replaced) out += c;
  }
  return out;
}

bool non_finite_token(const json& v) {
  if (!v.is_string()) return false;
  const std::string s = v.get<std::string>();
  return s.find("NaN") != std::string::npos || s.find("nan") != std::string::npos || s.find("Inf") != std::string::npos ||
         s.find("inf") != std::string::npos;
}

}  // namespace

std::vector<RawKey> parse_keys_json(const std::string& text, const std::string& path) {
  json doc;
  try {
    doc = json::parse(quote_non_finite(text));
  } catch (const json::exception& e) {
    throw InvalidInput(path + ": not JSON (" + json_error_text(e.what()) + ")");
  }
  if (!doc.is_object() || !doc.contains("keys") || !doc["keys"].is_array())
    throw InvalidInput(path + ": needs {\"keys\": [...]}");
  const auto& arr = doc["keys"];
  if (arr.empty()) throw InvalidInput(path + ": the key list is empty");
  std::vector<RawKey> out;
  for (size_t i = 0; i < arr.size(); ++i) {
    const auto& j = arr[i];
    const std::string where = path + ": key " + std::to_string(i);
    if (!j.is_object()) throw InvalidInput(where + " is not an object");
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "time" && it.key() != "weights" && it.key() != "portrait" && it.key() != "interp")
        throw InvalidInput(where + ": unknown field '" + it.key() + "'");
    if (j.contains("time") && non_finite_token(j["time"])) throw InvalidInput(where + ": time is not a finite number");
    if (!j.contains("time") || !j["time"].is_number()) throw InvalidInput(where + ": needs a number \"time\"");
    RawKey rk;
    rk.key.time = j["time"].get<double>();
    const std::string at = where + " (t=" + j["time"].dump() + ")";
    if (j.contains("interp")) {
      if (!j["interp"].is_string()) throw InvalidInput(at + ": interp must be a string");
      try {
        rk.key.interp = parse_interp(j["interp"].get<std::string>());
      } catch (const InvalidInput& e) {
        throw InvalidInput(at + ": " + e.what());
      }
    }
    const bool hw = j.contains("weights"), hp = j.contains("portrait");
    if (hw == hp) throw InvalidInput(at + ": give either \"weights\" or \"portrait\"");
    if (hw) {
      if (!j["weights"].is_object()) throw InvalidInput(at + ": weights must be {\"name\": value, ...}");
      rk.key.weights = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(arkit_names().size()));
      for (auto it = j["weights"].begin(); it != j["weights"].end(); ++it) {
        const int a = arkit_index(it.key());
        if (a < 0) throw InvalidInput(at + ": unknown ARKit name '" + it.key() + "'");
        if (non_finite_token(*it)) throw InvalidInput(at + ": " + it.key() + " is not a finite number");
        if (!it->is_number()) throw InvalidInput(at + ": " + it.key() + " is not a number");
        const double v = it->get<double>();
        if (!std::isfinite(v)) throw InvalidInput(at + ": " + it.key() + " is not a finite number");
        if (v < 0 || v > 1) throw InvalidInput(at + ": " + it.key() + " = " + it->dump() + " is outside [0,1]");
        rk.key.weights(a) = v;
      }
    } else {
      const auto& p = j["portrait"];
      if (!p.is_array()) throw InvalidInput(at + ": portrait must be an array of numbers");
      rk.key.portrait.resize(static_cast<Eigen::Index>(p.size()));
      for (size_t k = 0; k < p.size(); ++k) {
        if (!p[k].is_number())
          throw InvalidInput(at + ": portrait value " + std::to_string(k) + " is not a finite number");
        rk.key.portrait(k) = p[k].get<double>();
      }
      rk.has_portrait = true;
    }
    out.push_back(std::move(rk));
  }
  // NaN times cannot come from JSON; order and range are checked here, naming the key.
  for (size_t i = 0; i < out.size(); ++i) {
    if (out[i].key.time < 0) throw InvalidInput(path + ": key " + std::to_string(i) + ": time is negative");
    if (i && !(out[i].key.time > out[i - 1].key.time))
      throw InvalidInput(path + ": key " + std::to_string(i) + " (t=" + std::to_string(out[i].key.time) +
                         "): times out of order (the previous key is at t=" + std::to_string(out[i - 1].key.time) + ")");
  }
  return out;
}

std::vector<RawKey> read_keys_json(const std::string& path) {
  return parse_keys_json(read_file(path, 256ull << 20), path);  // 256 MB: far past any key list
}

}  // namespace mien
