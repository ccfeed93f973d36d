#include "common.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/io/file.h"
#include "mien/io/portrait_csv.h"

namespace mien::cli {

std::string default_data_dir() { return mien::default_data_dir(); }

std::string facekit_dir(const std::string& data) { return data + "/ICT-FaceKit/FaceXModel"; }

std::vector<std::string> default_takes(const std::string& data) {
  return list_takes(data + "/LiveLinkFace-takes");
}

FaceKit load_kit(const std::string& data) {
  std::cerr << "loading face kit from " << facekit_dir(data) << " ...\n";
  return FaceKit::load(facekit_dir(data));
}

Layout marker_layout(const std::string& path) {
  return read_layout(path.empty() ? default_layout_dir() + "/markers.csv" : path);
}

Layout portrait_layout(const std::string& path) {
  return read_layout(path.empty() ? default_layout_dir() + "/portrait.csv" : path);
}

MotionFrames frames_of_takes(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                             const std::vector<std::string>& takes) {
  MotionFrames all;
  for (size_t i = 0; i < takes.size(); ++i) {
    const Take t = read_livelink(takes[i]);
    std::cerr << "  take " << t.name << ": " << t.weights.rows() << " frames";
    if (t.dropouts) std::cerr << ", " << t.dropouts << " drop-outs skipped";
    if (t.clamped) std::cerr << ", " << t.clamped << " values clamped to [0,1]";
    std::cerr << "\n";
    if (t.missing_columns) {
      std::cerr << "  warning: " << takes[i] << " lacks " << t.missing_columns << " of 52 ARKit columns (read as 0):";
      for (size_t k = 0; k < t.missing.size() && k < 8; ++k) std::cerr << " " << t.missing[k];
      std::cerr << (t.missing.size() > 8 ? " ...\n" : "\n");
    }
    all.append(frames_from_take(kit, markers, portrait, t));
  }
  return all;
}

Eigen::MatrixXd portraits_for(const Database& db, const std::string& path) {
  Eigen::MatrixXd P = read_portraits(path);
  if (P.cols() != 2 * db.num_points())
    throw InvalidInput(path + ": portraits have " + std::to_string(P.cols() / 2) + " points, the database " +
                       std::to_string(db.num_points()));
  return P;
}

void refuse_outputs_over_inputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const NamedPath& out = outputs[i];
    if (out.path.empty()) continue;
    for (const NamedPath& in : inputs) {
      if (in.path.empty()) continue;
      // An input "x.csv" may be read from "x.csv.gz" (resolve_maybe_gz): both are the input.
      for (const std::string& p : {in.path, in.path + ".gz"})
        if ((p == in.path || std::filesystem::exists(p)) && same_file(out.path, p))
          throw InvalidInput(out.option + " " + out.path + ": is also the input " + in.option + " " + p +
                             " (refusing to overwrite an input; write somewhere else)");
    }
    for (size_t j = 0; j < i; ++j)
      if (!outputs[j].path.empty() && same_file(out.path, outputs[j].path))
        throw InvalidInput(out.option + " " + out.path + ": is also the output " + outputs[j].option +
                           " (one would overwrite the other)");
  }
}

void progress(const std::string& label, long i, long n) {
  static bool tty = isatty(2);
  if (!tty) {
    if (i == n) std::fprintf(stderr, "%s: %ld/%ld\n", label.c_str(), i, n);
    return;
  }
  std::fprintf(stderr, "\r%s: %ld/%ld", label.c_str(), i, n);
  if (i == n) std::fprintf(stderr, "\n");
}

std::vector<int> parse_int_list(const std::string& s, const std::string& what) {
  std::vector<int> out;
  for (double d : parse_double_list(s, what)) {
    if (d != static_cast<int>(d)) throw InvalidInput(what + ": '" + s + "' is not a list of integers");
    out.push_back(static_cast<int>(d));
  }
  return out;
}

std::vector<double> parse_double_list(const std::string& s, const std::string& what) {
  std::vector<double> out;
  size_t p = 0;
  while (p <= s.size() && !s.empty()) {
    size_t c = s.find(',', p);
    std::string f = s.substr(p, c == std::string::npos ? std::string::npos : c - p);
    double v;
    auto [q, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (ec != std::errc() || q != f.data() + f.size()) throw InvalidInput(what + ": bad number '" + f + "'");
    out.push_back(v);
    if (c == std::string::npos) break;
    p = c + 1;
  }
  return out;
}

}  // namespace mien::cli
