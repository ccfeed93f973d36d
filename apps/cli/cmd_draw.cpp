// mien draw: the line portrait of a posed face as SVG (and PNG through rsvg-convert).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "common.h"
#include "mien/anim/export.h"
#include "mien/core/errors.h"
#include "mien/draw/draw.h"
#include "mien/io/livelink.h"
#include "mien/io/portrait_csv.h"
#include "mien/poser/poser.h"

namespace mien::cli {
namespace {

// Single-quotes a path for the shell.
std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Converts an SVG file to PNG with rsvg-convert; throws IoError when it is missing or fails.
void svg_to_png(const std::string& svg, const std::string& png) {
  if (std::system("command -v rsvg-convert >/dev/null 2>&1") != 0)
    throw IoError("--png: rsvg-convert not found (install librsvg2-bin), the SVG " + svg + " was written");
  const std::string tmp = png + ".tmp.png";
  const std::string cmd = "rsvg-convert -o " + shell_quote(tmp) + " " + shell_quote(svg);
  if (std::system(cmd.c_str()) != 0) {
    std::filesystem::remove(tmp);
    throw IoError("--png: rsvg-convert failed on " + svg);
  }
  std::filesystem::rename(tmp, png);
}

// The database frames' weight for --max-weight NAME: a face kit expression (jawOpen,
// mouthSmile_L) or an ARKit name in either form (MouthSmileLeft, mouthSmileLeft), which the rest
// of the CLI reads and writes (Live Link CSV columns, glTF targets).
Eigen::VectorXd weight_by_name(const Database& db, const std::string& db_path, const std::string& name) {
  if (db.frames.weights.cols() != static_cast<Eigen::Index>(db.weight_names.size()) || db.weight_names.empty())
    throw InvalidInput(db_path + ": the database holds no frame weights for --max-weight (rebuild it with mien build-db)");
  const auto it = std::find(db.weight_names.begin(), db.weight_names.end(), name);
  if (it != db.weight_names.end()) return db.frames.weights.col(it - db.weight_names.begin());
  if (const int a = arkit_index(name); a >= 0) {
    const Eigen::VectorXd w = arkit_from_ict(db.frames.weights, db.weight_names).col(a);
    if (!(w.maxCoeff() > 0))
      throw InvalidInput("draw: --max-weight " + name + ": no frame of " + db_path + " has it above 0" +
                         (arkit_names()[a] == "TongueOut" ? " (the face kit has no tongue shape)" : ""));
    return w;
  }
  std::vector<std::string> all = arkit_names();
  all.insert(all.end(), db.weight_names.begin(), db.weight_names.end());
  const std::string near = closest_name(name, all);
  throw InvalidInput("draw: --max-weight '" + name + "': no expression weight of that name" +
                     (near.empty() ? "" : " (did you mean '" + near + "'?)") +
                     "; give an ARKit name as in a Live Link Face CSV header (the 52 columns after BlendShapeCount "
                     "of any take in data/LiveLinkFace-takes: JawOpen, MouthSmileLeft; camelCase also) or a face kit "
                     "name (jawOpen, mouthSmile_L)");
}

void cmd_draw(CLI::App& app) {
  auto* c = app.add_subcommand(
      "draw",
      "Draw the line portrait of a posed face as SVG: smooth variable-width strokes through the\n"
      "portrait's curves (brows, eyes, nose, lips), the head outline, jaw line and nose sides taken\n"
      "from the default face posed for that portrait, and optional detail strokes (docs/DRAWING.md)");
  auto data = std::make_shared<std::string>(default_data_dir());
  auto db_path = std::make_shared<std::string>(), in = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>(), png = std::make_shared<std::string>();
  auto row = std::make_shared<int>(0), frame = std::make_shared<int>(-1), size = std::make_shared<int>(800);
  auto max_weight = std::make_shared<std::string>();
  auto neutral = std::make_shared<bool>(false), no_sil = std::make_shared<bool>(false);
  auto points = std::make_shared<bool>(false);
  auto detail = std::make_shared<double>(0.0);
  auto deformer = std::make_shared<std::string>("blendshapes");
  input(c->add_option("--db", *db_path, "database file (mien build-db)")->required());
  auto* o_in = input(c->add_option("--portrait", *in, "portrait CSV (x0,y0,…, cm) to draw"));
  c->add_option("--row", *row, "which row of the portrait CSV")->capture_default_str();
  auto* o_frame = c->add_option("--frame", *frame, "draw database frame N's portrait instead of a CSV");
  auto* o_max = c->add_option("--max-weight", *max_weight,
                              "draw the database frame where this expression is strongest: an ARKit name (JawOpen, "
                              "MouthSmileLeft, as in a Live Link Face CSV; or jawOpen) or a face kit name (mouthSmile_L)");
  auto* o_neu = c->add_flag("--neutral", *neutral, "draw the database's neutral portrait");
  o_in->excludes(o_frame)->excludes(o_max)->excludes(o_neu);
  o_frame->excludes(o_max)->excludes(o_neu);
  o_max->excludes(o_neu);
  output(c->add_option("--out", *out, "SVG file to write")->required());
  output(c->add_option("--png", *png, "also write a PNG (needs rsvg-convert)"));
  c->add_option("--detail", *detail, "level of detail strokes, 0 (none) to 1 (all candidates)")
      ->capture_default_str()
      ->check(real_range(0, 1));
  c->add_flag("--no-silhouettes", *no_sil, "feature strokes only (no face outline, jaw or nose sides)");
  c->add_flag("--control-points", *points, "mark the portrait's control points in red");
  c->add_option("--size", *size, "pixels of the image's longer side")->capture_default_str()->check(CLI::Range(64, 8192));
  c->add_option("--deformer", *deformer, "how the face is posed: blendshapes (default) or markers")->capture_default_str();
  data_folder(c->add_option("--data", *data, "data folder (face kit)")->capture_default_str());
  c->callback([=] {
    const auto t0 = std::chrono::steady_clock::now();
    // An --out named .png got an SVG under that name (a viewer then shows nothing): said first.
    if (!has_extension(*out, ".svg"))
      throw InvalidInput(*out + ": --out is the SVG drawing, its name must end in .svg" +
                         (has_extension(*out, ".png") ? " (for a PNG give --out NAME.svg --png " + *out + ")" : ""));
    if (!png->empty() && !has_extension(*png, ".png")) throw InvalidInput(*png + ": --png's name must end in .png");
    const DeformerKind kind = parse_deformer(*deformer);
    const Database db = open_database(*db_path);
    Eigen::RowVectorXd p;
    std::string what;
    if (!in->empty()) {
      const Eigen::MatrixXd P = read_portraits(*in);
      if (*row < 0 || *row >= P.rows()) throw InvalidInput(*in + ": no row " + std::to_string(*row) + " (its rows: 0 to " + std::to_string(P.rows() - 1) + ")");
      if (P.cols() != 2 * db.num_points())
        throw InvalidInput(*in + ": " + std::to_string(P.cols() / 2) + " points, the database has " +
                           std::to_string(db.num_points()));
      p = P.row(*row);
      what = *in + " row " + std::to_string(*row);
    } else if (*frame >= 0) {
      if (*frame >= db.size()) throw InvalidInput(*db_path + ": no frame " + std::to_string(*frame));
      p = db.frames.portraits.row(*frame);
      what = "frame " + std::to_string(*frame);
    } else if (!max_weight->empty()) {
      const Eigen::VectorXd w = weight_by_name(db, *db_path, *max_weight);
      Eigen::Index best;
      w.maxCoeff(&best);
      p = db.frames.portraits.row(best);
      what = "frame " + std::to_string(best) + " (max " + *max_weight + " = " + std::to_string(w(best)) + ")";
    } else if (*neutral) {
      p = db.neutral_portrait;
      what = "the neutral portrait";
    } else {
      throw InvalidInput("draw: give --portrait, --frame, --max-weight or --neutral");
    }
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    std::string pose_note;
    if (!*no_sil || *detail > 0) {
      const FaceKit kit = load_kit(*data);
      Poser poser(db, kit);
      poser.add_face("default");
      const Match m = match_portrait(db, p, 3);
      V = poser.posed(0, m, kind);
      F = skin_triangles(kit.neutral());
      if (m.far) pose_note = "; WARNING: the portrait is far from anything in the database";
    }
    DrawOptions opt;
    opt.detail = *detail;
    opt.silhouettes = !*no_sil;
    const Drawing d = draw_portrait(p, db.portrait_layout, V, F, opt);
    SvgOptions so;
    so.size = *size;
    if (*points) so.control_points = p;
    write_svg(*out, d, so);
    if (!png->empty()) svg_to_png(*out, *png);
    int counts[4] = {0, 0, 0, 0};
    for (const Stroke& s : d.strokes)
      counts[s.kind == "feature" ? 0 : s.kind == "silhouette" ? 1 : s.kind == "nose" ? 2 : 3]++;
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("wrote %s%s%s: %s, %d feature, %d silhouette, %d nose, %d detail strokes, %.1f s%s\n", out->c_str(),
                png->empty() ? "" : " and ", png->c_str(), what.c_str(), counts[0], counts[1], counts[2], counts[3],
                secs, pose_note.c_str());
  });
}

}  // namespace

void register_draw(CLI::App& app) { cmd_draw(app); }

}  // namespace mien::cli
