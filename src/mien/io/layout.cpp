#include "mien/io/layout.h"

#include <charconv>
#include <cstdlib>
#include <sstream>
#include <unordered_map>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {

std::vector<int> Layout::vertices() const {
  std::vector<int> v;
  for (const auto& p : points) v.push_back(p.vertex);
  return v;
}

std::optional<int> Layout::index_of(std::string_view name) const {
  for (int i = 0; i < size(); ++i)
    if (points[i].name == name) return i;
  return std::nullopt;
}

std::vector<int> Layout::in_region(const std::string& region) const {
  std::vector<int> idx;
  for (int i = 0; i < size(); ++i)
    if (points[i].region == region) idx.push_back(i);
  return idx;
}

std::vector<std::string> Layout::regions() const {
  std::vector<std::string> r;
  for (const auto& p : points)
    if (std::find(r.begin(), r.end(), p.region) == r.end()) r.push_back(p.region);
  return r;
}

void Layout::check_vertices(int num_vertices) const {
  for (const auto& p : points)
    if (p.vertex < 0 || p.vertex >= num_vertices)
      throw InvalidInput(name + ":" + std::to_string(p.line) + ": point " + p.name + " names vertex " +
                         std::to_string(p.vertex) + ", the mesh has " + std::to_string(num_vertices));
}

Layout parse_layout(const std::string& text, const std::string& name) {
  Layout L;
  L.source = text;
  L.name = name;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  std::unordered_map<std::string, int> col;
  std::unordered_map<std::string, int> lines_of;  // point name → its line
  auto fail = [&](const std::string& what) {
    throw InvalidInput(name + ":" + std::to_string(lineno) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (col.empty()) {
      for (int i = 0; i < static_cast<int>(f.size()); ++i) col[f[i]] = i;
      for (const char* need : {"index", "name", "vertex", "region"})
        if (!col.count(need)) fail(std::string("header lacks column '") + need + "' (not a layout file?)");
      continue;
    }
    auto get = [&](const char* c) -> std::string {
      auto it = col.find(c);
      if (it == col.end()) return {};
      if (it->second >= static_cast<int>(f.size())) fail("row too short");
      return f[it->second];
    };
    auto num = [&](const char* c, int dflt) {
      std::string s = get(c);
      if (s.empty()) return dflt;
      int v = 0;
      auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (ec != std::errc() || p != s.data() + s.size()) fail(std::string("bad ") + c + " '" + printable(s) + "'");
      return v;
    };
    if (num("index", -1) != L.size()) fail("index must count up from 0");
    LayoutPoint p;
    p.name = get("name");
    p.vertex = num("vertex", -1);
    if (p.vertex < 0) fail("vertex must be >= 0");
    p.region = get("region");
    if (p.region.empty()) fail("empty region");
    p.curve = get("curve");
    p.closed = num("closed", 0) != 0;
    p.mirror = num("mirror", -1);
    if (p.mirror < -1) fail("mirror must be a point index or -1 (none)");
    p.stable = num("stable", 0) != 0;
    p.line = lineno;
    // Points are looked up by name (index_of): a repeated name would make the second unreachable.
    if (!p.name.empty())
      if (const auto& [it, fresh] = lines_of.emplace(p.name, lineno); !fresh)
        fail("point name '" + printable(p.name) + "' already on line " + std::to_string(it->second));
    L.points.push_back(p);
  }
  if (L.points.empty()) throw InvalidInput(name + ": no layout points");
  for (const auto& p : L.points)
    if (p.mirror >= L.size())
      throw InvalidInput(name + ":" + std::to_string(p.line) + ": point " + p.name + " mirrors missing index " +
                         std::to_string(p.mirror));
  return L;
}

Layout read_layout(const std::string& path) { return parse_layout(read_file(path), path); }

void check_portrait_layout(const Layout& L) {
  for (const auto& p : L.points)
    if (p.curve.empty())
      throw InvalidInput(L.name + ":" + std::to_string(p.line) + ": not a portrait layout: point " + p.name +
                         " is on no curve (a portrait layout has a curve column; is this the marker or landmark layout?)");
}

void check_marker_layout(const Layout& L) {
  int stable = 0;
  for (const auto& p : L.points) stable += p.stable;
  if (stable < 3)
    throw InvalidInput(L.name + ": not a marker layout: " + std::to_string(stable) +
                       " points marked stable, the head's alignment needs at least 3 (a marker layout has a "
                       "stable column; is this the portrait or landmark layout?)");
}

}  // namespace mien
