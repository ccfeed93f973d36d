#include "mien/io/livelink.h"

#include <algorithm>
#include <cmath>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <unordered_map>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {

const std::vector<std::string>& arkit_names() {
  static const std::vector<std::string> names = {
      "EyeBlinkLeft",     "EyeLookDownLeft",    "EyeLookInLeft",     "EyeLookOutLeft",
      "EyeLookUpLeft",    "EyeSquintLeft",      "EyeWideLeft",       "EyeBlinkRight",
      "EyeLookDownRight", "EyeLookInRight",     "EyeLookOutRight",   "EyeLookUpRight",
      "EyeSquintRight",   "EyeWideRight",       "JawForward",        "JawRight",
      "JawLeft",          "JawOpen",            "MouthClose",        "MouthFunnel",
      "MouthPucker",      "MouthRight",         "MouthLeft",         "MouthSmileLeft",
      "MouthSmileRight",  "MouthFrownLeft",     "MouthFrownRight",   "MouthDimpleLeft",
      "MouthDimpleRight", "MouthStretchLeft",   "MouthStretchRight", "MouthRollLower",
      "MouthRollUpper",   "MouthShrugLower",    "MouthShrugUpper",   "MouthPressLeft",
      "MouthPressRight",  "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft",
      "MouthUpperUpRight", "BrowDownLeft",      "BrowDownRight",     "BrowInnerUp",
      "BrowOuterUpLeft",  "BrowOuterUpRight",   "CheekPuff",         "CheekSquintLeft",
      "CheekSquintRight", "NoseSneerLeft",      "NoseSneerRight",    "TongueOut"};
  return names;
}

namespace {

// How far outside [0,1] a value may be and still be read (clamped) as a weight.
constexpr double kWeightSlack = 0.5;

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  size_t s = 0;
  for (;;) {
    size_t c = line.find(',', s);
    std::string_view f = line.substr(s, c == std::string_view::npos ? std::string_view::npos : c - s);
    while (!f.empty() && (f.back() == '\r' || f.back() == ' ')) f.remove_suffix(1);
    while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
    out.push_back(f);
    if (c == std::string_view::npos) break;
    s = c + 1;
  }
  return out;
}

std::string stem_of(const std::string& path) {
  std::string s = std::filesystem::path(path).filename().string();
  for (const char* ext : {".gz", ".csv"})
    if (s.size() > strlen(ext) && s.ends_with(ext)) s.resize(s.size() - strlen(ext));
  return s;
}

}  // namespace

Take parse_livelink(const std::string& text, const std::string& name) {
  Take take;
  take.name = stem_of(name);
  std::string_view all(text);
  size_t eol = all.find('\n');
  if (all.empty() || all.find('\0') != std::string_view::npos)
    throw InvalidInput(name + ": not a Live Link Face CSV (empty or binary)");
  const auto header = split(all.substr(0, eol));
  std::unordered_map<std::string_view, int> col;
  for (int i = 0; i < static_cast<int>(header.size()); ++i)
    if (!header[i].empty() && !col.emplace(header[i], i).second)
      throw InvalidInput(name + ":1: column '" + printable(header[i]) + "' appears twice in the header");
  if (!col.count("Timecode") || !col.count("BlendShapeCount"))
    throw InvalidInput(name + ": not a Live Link Face CSV (header lacks Timecode/BlendShapeCount)");
  const auto& names = arkit_names();
  std::vector<int> src(names.size(), -1);
  for (size_t k = 0; k < names.size(); ++k) {
    auto it = col.find(names[k]);
    if (it != col.end()) src[k] = it->second;
    else {
      ++take.missing_columns;
      take.missing.push_back(names[k]);
    }
  }
  // Live Link Face's own columns besides the 52 shapes: the head and eye rotations.
  static const char* const kOwn[] = {"Timecode",   "BlendShapeCount", "HeadYaw",      "HeadPitch",    "HeadRoll",
                                     "LeftEyeYaw", "LeftEyePitch",    "LeftEyeRoll",  "RightEyeYaw",  "RightEyePitch",
                                     "RightEyeRoll"};
  for (const auto& h : header) {
    if (h.empty() || std::find(names.begin(), names.end(), h) != names.end() ||
        std::find(std::begin(kOwn), std::end(kOwn), h) != std::end(kOwn))
      continue;
    take.unknown.push_back(printable(h));
  }
  if (take.missing_columns == static_cast<int>(names.size())) {
    std::string seen;
    for (size_t k = 0; k < take.unknown.size() && k < 4; ++k) seen += (k ? ", " : "") + take.unknown[k];
    throw InvalidInput(name + ": not a Live Link Face CSV (no ARKit blendshape columns such as EyeBlinkLeft" +
                       (seen.empty() ? std::string() : "; the header has " + seen + (take.unknown.size() > 4 ? ", ..." : "")) +
                       ")");
  }
  const int tc = col["Timecode"], bc = col["BlendShapeCount"];

  std::vector<double> vals;
  int line = 1;
  size_t pos = eol == std::string_view::npos ? all.size() : eol + 1;
  while (pos < all.size()) {
    size_t e = all.find('\n', pos);
    std::string_view row = all.substr(pos, e == std::string_view::npos ? std::string_view::npos : e - pos);
    pos = e == std::string_view::npos ? all.size() : e + 1;
    ++line;
    if (row.empty() || row == "\r") continue;
    const auto f = split(row);
    auto where = [&] { return name + ":" + std::to_string(line) + ": "; };
    if (static_cast<int>(f.size()) <= bc) throw InvalidInput(where() + "row too short");
    int count = 0;
    auto [p, ec] = std::from_chars(f[bc].data(), f[bc].data() + f[bc].size(), count);
    if (ec != std::errc() || p != f[bc].data() + f[bc].size()) throw InvalidInput(where() + "BlendShapeCount is not a number");
    if (count < 0) throw InvalidInput(where() + "BlendShapeCount " + std::to_string(count) + " is negative");
    if (count == 0) {  // a tracking drop-out: two fields only
      ++take.dropouts;
      continue;
    }
    if (f.size() != header.size())
      throw InvalidInput(where() + "has " + std::to_string(f.size()) + " fields, header has " +
                         std::to_string(header.size()) + " (truncated file?)");
    for (size_t k = 0; k < names.size(); ++k) {
      double v = 0;
      if (src[k] >= 0) {
        std::string_view s = f[src[k]];
        auto [q, ec2] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (ec2 != std::errc() || q != s.data() + s.size() || !std::isfinite(v))
          throw InvalidInput(where() + "bad value for " + names[k]);
        // Live Link Face overshoots [0,1] slightly (clamped and counted); far outside is not a weight.
        if (v < -kWeightSlack || v > 1 + kWeightSlack)
          throw InvalidInput(where() + names[k] + " = " + printable(s) + " is not a blendshape weight (outside [0,1])");
        if (v < 0 || v > 1) {
          v = std::clamp(v, 0.0, 1.0);
          ++take.clamped;
        }
      }
      vals.push_back(v);
    }
    take.timecodes.emplace_back(f[tc]);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(take.timecodes.size());
  if (n == 0) throw InvalidInput(name + ": no valid frames");
  take.weights = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      vals.data(), n, static_cast<Eigen::Index>(names.size()));
  return take;
}

Take read_livelink(const std::string& path) { return parse_livelink(read_file(path), path); }

std::string livelink_column_warning(const Take& take, const std::string& path) {
  if (take.missing.empty()) return {};
  // Names listed up to a few: a take with most columns gone says how many instead.
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (size_t k = 0; k < v.size() && k < 6; ++k) s += (k ? ", " : "") + v[k];
    return v.size() > 6 ? s + ", ..." : s;
  };
  std::string w = path + ": warning: " + std::to_string(take.missing.size()) + " of " +
                  std::to_string(arkit_names().size()) + " ARKit columns missing, read as 0: " + list(take.missing);
  if (!take.unknown.empty()) w += "; unknown columns: " + list(take.unknown) + " (misspelt?)";
  return w;
}

std::vector<std::string> list_takes(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw IoError(dir + ": no takes folder (run scripts/fetch-data)");
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (p.ends_with(".csv") || p.ends_with(".csv.gz")) out.push_back(p);
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw IoError(dir + ": no .csv or .csv.gz takes");
  return out;
}

std::string livelink_timecode(double seconds) {
  // Thousandths of a 60 fps frame, rounded once so the fields never disagree (59.9995 → next).
  const long long milli = std::llround(std::max(seconds, 0.0) * 60000.0);
  const long long frames = milli / 1000, s = frames / 60;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld:%02lld.%03lld", s / 3600, (s / 60) % 60, s % 60, frames % 60,
                milli % 1000);
  return buf;
}

double livelink_seconds(const std::string& tc) {
  int h = 0, m = 0, s = 0, f = 0, n = 0;
  unsigned milli = 0;
  int used = 0;
  const int got = std::sscanf(tc.c_str(), "%d:%d:%d:%d%n", &h, &m, &s, &f, &n);
  if (got != 4 || h < 0 || m < 0 || m > 59 || s < 0 || s > 59 || f < 0 || f > 59)
    throw InvalidInput("timecode '" + tc + "' is not HH:MM:SS:FF.mmm");
  used = n;
  if (tc[used] == '.') {
    int k = 0;
    if (std::sscanf(tc.c_str() + used + 1, "%3u%n", &milli, &k) != 1 || k != 3)
      throw InvalidInput("timecode '" + tc + "' is not HH:MM:SS:FF.mmm");
    used += 1 + k;
  }
  if (tc[used] != '\0') throw InvalidInput("timecode '" + tc + "' is not HH:MM:SS:FF.mmm");
  return h * 3600.0 + m * 60.0 + s + (f + milli / 1000.0) / 60.0;
}

void write_livelink(const std::string& path, const Eigen::MatrixXd& W, double fps) {
  const auto& names = arkit_names();
  if (W.cols() != static_cast<Eigen::Index>(names.size()))
    throw InvalidInput(path + ": weights must have 52 ARKit columns");
  if (!(fps > 0) || !std::isfinite(fps)) throw InvalidInput(path + ": fps must be a positive number");
  if (!W.allFinite()) throw InvalidInput(path + ": a weight is not a finite number");
  write_file_atomic(path, [&](std::ostream& o) {
    o << "Timecode,BlendShapeCount";
    for (const auto& n : names) o << ',' << n;
    o << ",HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,"
         "RightEyePitch,RightEyeRoll\n";
    char buf[512];
    for (Eigen::Index r = 0; r < W.rows(); ++r) {
      o << livelink_timecode(static_cast<double>(r) / fps) << ',' << 61;
      for (Eigen::Index c = 0; c < W.cols(); ++c) {
        // Shortest fixed form that reads back exactly (real takes use 10 decimals).
        auto [end, ec] = std::to_chars(buf, buf + sizeof buf, W(r, c), std::chars_format::fixed);
        o << ',' << std::string_view(buf, ec == std::errc() ? end - buf : 0);
      }
      o << ",0,0,0,0,0,0,0,0,0\n";
    }
  });
}

}  // namespace mien
