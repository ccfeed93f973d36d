#include "mien/character/arkit.h"

#include <cctype>
#include <map>

#include "mien/io/livelink.h"

namespace mien {

namespace {

// Splits a name into lower-case words at separators, case changes and letter/digit runs
// ("blendShape1.eyeBlink_L" → blend shape1 eye blink l).
std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(cur);
    cur.clear();
  };
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (!std::isalnum(c)) { flush(); continue; }
    const bool upper = std::isupper(c);
    if (upper && !cur.empty()) {
      const unsigned char prev = static_cast<unsigned char>(s[i - 1]);
      const bool next_lower = i + 1 < s.size() && std::islower(static_cast<unsigned char>(s[i + 1]));
      if (std::islower(prev) || std::isdigit(prev) || (std::isupper(prev) && next_lower)) flush();
    }
    cur += static_cast<char>(std::tolower(c));
  }
  flush();
  for (auto& w : out) {
    if (w == "l") w = "left";
    if (w == "r") w = "right";
  }
  return out;
}

std::string join(const std::vector<std::string>& w, size_t from) {
  std::string s;
  for (size_t i = from; i < w.size(); ++i) s += w[i];
  return s;
}

const std::map<std::string, std::string>& arkit_keys() {
  static const std::map<std::string, std::string> m = [] {
    std::map<std::string, std::string> k;
    for (std::string n : arkit_names()) {
      const std::string key = join(words(n), 0);
      n[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(n[0])));
      k[key] = n;
    }
    return k;
  }();
  return m;
}

}  // namespace

std::string blendshape_key(const std::string& name) { return join(words(name), 0); }

std::string arkit_camel_name(const std::string& name) {
  const auto w = words(name);
  const auto& keys = arkit_keys();
  for (size_t from = 0; from < w.size(); ++from) {
    auto it = keys.find(join(w, from));
    if (it != keys.end()) return it->second;
  }
  return "";
}

BlendshapeMatch match_blendshapes(const std::vector<std::string>& morph_names, const std::vector<std::string>& kit) {
  BlendshapeMatch m;
  m.morph.assign(kit.size(), -1);
  m.share.assign(kit.size(), 0.0);
  std::map<std::string, int> kit_key;
  for (size_t e = 0; e < kit.size(); ++e) kit_key[blendshape_key(kit[e])] = static_cast<int>(e);
  for (size_t t = 0; t < morph_names.size(); ++t) {
    const auto w = words(morph_names[t]);
    // The longest tail of the name that is a kit expression or an ARKit shape.
    std::vector<std::pair<int, double>> targets;
    for (size_t from = 0; from < w.size() && targets.empty(); ++from) {
      const std::string k = join(w, from);
      if (auto it = kit_key.find(k); it != kit_key.end()) {
        targets.push_back({it->second, 1.0});
      } else if (arkit_keys().count(k)) {
        auto l = kit_key.find(k + "left"), r = kit_key.find(k + "right");
        if (l != kit_key.end() && r != kit_key.end()) targets = {{l->second, 0.5}, {r->second, 0.5}};
        else targets.push_back({-1, 0});  // an ARKit shape the kit lacks (tongueOut)
      }
    }
    bool used = false;
    for (auto [e, s] : targets)
      if (e >= 0 && m.morph[e] < 0) m.morph[e] = static_cast<int>(t), m.share[e] = s, used = true;
    if (!used) m.ignored.push_back(morph_names[t]);
  }
  for (int v : m.morph) m.covered += v >= 0;
  auto has = [&](const std::string& n) {
    auto it = kit_key.find(blendshape_key(n));
    return it != kit_key.end() && m.morph[it->second] >= 0;
  };
  m.ok = m.covered >= 40 && has("jawOpen") && has("eyeBlink_L") && has("eyeBlink_R");
  return m;
}

}  // namespace mien
