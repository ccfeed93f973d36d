// Portrait editing from the command line: motion propagation (propagate, propagate-eval) and the
// component library (library, assemble).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"
#include "mien/draw/draw.h"
#include "mien/io/file.h"
#include "mien/io/portrait_csv.h"
#include "mien/poser/handles.h"
#include "mien/refine/refine.h"

namespace mien::cli {
namespace fs = std::filesystem;

namespace {

Database load_with(const std::string& path, bool propagation, bool library) {
  Database db = open_database(path);
  if (propagation && db.propagation.empty())
    throw InvalidInput(path + ": database has no propagation model (rebuild it with mien build-db)");
  if (library && db.library.empty())
    throw InvalidInput(path + ": database has no component library (rebuild it with mien build-db)");
  return db;
}

Eigen::MatrixXd read_checked(const std::string& path, const Database& db) {
  const Eigen::MatrixXd P = read_portraits(path);
  if (P.cols() != 2 * db.num_points())
    throw InvalidInput(path + ": portraits have " + std::to_string(P.cols() / 2) + " points, the database " +
                       std::to_string(db.num_points()));
  if (P.rows() == 0) throw InvalidInput(path + ": no portraits");
  return P;
}

// One drawing in a contact sheet: strokes (portrait space, cm) and a caption.
struct Panel {
  std::vector<Stroke> strokes;
  std::string label;
};

// Returns an SVG of panels in rows (each row with an optional bold title above), every panel
// centred in a cell of the same size (the largest panel plus a border), captions underneath.
// common_frame: shift every panel by the same amount (the centre of all of them), so the panels
// compare point for point; else centre each panel on its own bounds.
std::string panel_sheet(const std::vector<std::vector<Panel>>& rows, const std::vector<std::string>& titles,
                        int px_per_cell, bool common_frame = false) {
  Eigen::AlignedBox2d all;
  for (const auto& row : rows)
    for (const auto& p : row)
      if (!p.strokes.empty()) all.extend(stroke_bounds(p.strokes));
  Eigen::Vector2d extent = Eigen::Vector2d::Constant(0.5);
  size_t columns = 1;
  for (const auto& row : rows) {
    columns = std::max(columns, row.size());
    for (const auto& p : row)
      if (!p.strokes.empty()) extent = extent.cwiseMax(common_frame ? all.sizes() : stroke_bounds(p.strokes).sizes());
  }
  const Eigen::Vector2d cell = extent + Eigen::Vector2d::Constant(0.3 * extent.maxCoeff());
  const bool any_title = std::any_of(titles.begin(), titles.end(), [](const std::string& t) { return !t.empty(); });
  const double label_h = 0.2 * cell.y(), title_h = any_title ? 0.25 * cell.y() : 0.0;
  const double row_h = title_h + cell.y() + label_h;
  struct Text {
    double x, y;
    std::string text;
    bool title;
  };
  std::vector<Text> texts;
  Drawing sheet;
  for (size_t k = 0; k < rows.size(); ++k) {
    if (k < titles.size() && !titles[k].empty())
      texts.push_back({0.05 * cell.x(), -(k * row_h + 0.75 * title_h), titles[k], true});
    for (size_t j = 0; j < rows[k].size(); ++j) {
      const Panel& p = rows[k][j];
      const Eigen::Vector2d at((j + 0.5) * cell.x(), -(k * row_h + title_h + 0.5 * cell.y()));
      if (!p.strokes.empty()) {
        const Eigen::Vector2d shift = at - (common_frame ? all : stroke_bounds(p.strokes)).center();
        for (Stroke s : p.strokes) {
          for (auto& q : s.points) q += shift;
          sheet.strokes.push_back(std::move(s));
        }
      }
      texts.push_back({at.x(), at.y() - 0.5 * cell.y() - 0.7 * label_h, p.label, false});
    }
  }
  sheet.bounds = Eigen::AlignedBox2d(Eigen::Vector2d(0, -static_cast<double>(rows.size()) * row_h),
                                     Eigen::Vector2d(columns * cell.x(), 0));
  SvgOptions so;
  so.margin = 0;
  const double width_cells = columns, height_cells = rows.size() * row_h / cell.x();
  so.size = static_cast<int>(px_per_cell * std::max(width_cells, height_cells));
  std::string svg = svg_of(sheet, so);
  // Captions in the pixel frame svg_of uses (margin 0: x right, y down from the top).
  const double scale = so.size / std::max(sheet.bounds.sizes().x(), sheet.bounds.sizes().y());
  const double font = std::max(8.0, 0.09 * cell.x() * scale);
  std::ostringstream t;
  t.setf(std::ios::fixed);
  t.precision(1);
  t << "<g class=\"labels\" font-family=\"sans-serif\" fill=\"#444\">\n";
  for (const auto& l : texts)
    t << "<text x=\"" << (l.x - sheet.bounds.min().x()) * scale << "\" y=\"" << (sheet.bounds.max().y() - l.y) * scale
      << "\" font-size=\"" << (l.title ? 1.3 * font : font) << "\" text-anchor=\"" << (l.title ? "start" : "middle")
      << "\"" << (l.title ? " font-weight=\"bold\"" : "") << ">" << l.text << "</text>\n";
  t << "</g>\n";
  svg.insert(svg.rfind("</svg>"), t.str());
  return svg;
}

// Parses a point list (--fixed, --pinned): comma-separated point indices and/or layout region
// names (all their points).
std::vector<int> parse_points(const std::string& text, const Layout& layout, const std::string& what = "--fixed") {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw InvalidInput(what + ": empty entry in '" + text + "'");
    if (std::isdigit(static_cast<unsigned char>(item[0])) || item[0] == '-') {
      const std::vector<int> v = parse_int_list(item, what);
      out.insert(out.end(), v.begin(), v.end());
    } else {
      const std::vector<int> r = layout.in_region(item);
      if (r.empty()) throw InvalidInput(what + ": '" + item + "' is neither a point index nor a layout region");
      out.insert(out.end(), r.begin(), r.end());
    }
  }
  if (out.empty()) throw InvalidInput(what + ": no points");
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

void cmd_propagate(CLI::App& app) {
  auto* c = app.add_subcommand(
      "propagate",
      "Move some portrait points and let the rest follow (hierarchical PCA, the paper's Section 6).\n"
      "For each row: start from the FROM portrait, move the --fixed points to their positions in the TO\n"
      "row, propagate, write the result. The moved points stay exactly where TO puts them, the --pinned\n"
      "points exactly where FROM has them (points the user placed earlier); --scope limits how far the\n"
      "motion spreads.");
  struct Opts {
    std::string db, from, to, fixed, pinned, out, svg, scope;
    bool off = false;
    int svg_row = 0;
  };
  auto o = std::make_shared<Opts>();
  input(c->add_option("--db", o->db, "database file (mien build-db)")->required());
  input(c->add_option("--portraits", o->from,
                "FROM portrait CSV (x0,y0,…, cm); one row is used for every TO row (default: the database's "
                "neutral portrait)"));
  input(c->add_option("--targets", o->to, "TO portrait CSV: where the moved points go (other points ignored)")->required());
  c->add_option("--fixed", o->fixed,
                "the moved points: indices and/or region names, e.g. 26,27,28 or lower_lip,nose "
                "(indices 0..70 and regions as in layouts/portrait.csv)")
      ->required();
  c->add_option("--pinned", o->pinned,
                "points held where FROM has them (hard constraints of the propagation): indices and/or region "
                "names, as --fixed");
  c->add_option("--scope", o->scope,
                "how far the motion spreads: region (the moved points' regions), half (their upper or lower "
                "face), face (the whole face, the paper's Algorithm 1); default: the database's");
  output(c->add_option("--out", o->out, "portrait CSV to write")->required());
  c->add_flag("--off", o->off, "no propagation: only the moved points change");
  output(c->add_option("--svg", o->svg, "also draw one row (--svg-row) as an SVG: start, propagation off, on, target"));
  c->add_option("--svg-row", o->svg_row, "row drawn by --svg")->capture_default_str();
  c->callback([o] {
    Database db = load_with(o->db, !o->off, false);
    if (!o->scope.empty()) db.propagation.options.scope = parse_scope(o->scope);
    const Eigen::MatrixXd from = o->from.empty() ? Eigen::MatrixXd(db.neutral_portrait) : read_checked(o->from, db);
    const Eigen::MatrixXd to = read_checked(o->to, db);
    if (from.rows() != 1 && from.rows() != to.rows())
      throw InvalidInput(o->from + ": " + std::to_string(from.rows()) + " rows, " + o->to + " has " +
                         std::to_string(to.rows()) + " (give one FROM row or as many as TO)");
    const std::vector<int> moved = parse_points(o->fixed, db.portrait_layout);
    const std::vector<int> pinned =
        o->pinned.empty() ? std::vector<int>{} : parse_points(o->pinned, db.portrait_layout, "--pinned");
    for (const auto* list : {&moved, &pinned})
      for (int p : *list)
        if (p < 0 || p >= db.num_points())
          throw InvalidInput(std::string(list == &moved ? "--fixed" : "--pinned") + ": point " + std::to_string(p) +
                             " outside 0.." + std::to_string(db.num_points() - 1));
    // Checked before --out is written: a bad --svg-row must leave it as it was.
    if (!o->svg.empty() && (o->svg_row < 0 || o->svg_row >= to.rows()))
      throw InvalidInput("--svg-row: " + o->to + " has no row " + std::to_string(o->svg_row));
    Eigen::MatrixXd out(to.rows(), to.cols());
    std::vector<int> handled;  // what moves: --fixed with its handles' points (the same every row)
    for (Eigen::Index r = 0; r < to.rows(); ++r) {
      const Eigen::RowVectorXd f = from.row(from.rows() == 1 ? 0 : r);
      const HandleDrag h = with_handles(db.portrait_layout, f, to.row(r), moved, pinned);  // a mouth corner moves as one
      out.row(r) = o->off ? move_points(f, h.to, h.moved) : db.propagation.propagate(f, h.to, h.moved, pinned);
      handled = h.moved;
    }
    write_portraits(o->out, out);
    if (!o->svg.empty()) {
      const int r = o->svg_row;
      const Eigen::RowVectorXd f = from.row(from.rows() == 1 ? 0 : r);
      FeatureOptions fo;
      fo.nose_bridge = true;
      auto panel = [&](const Eigen::RowVectorXd& P, const std::string& label) {
        return Panel{feature_strokes(P, db.portrait_layout, fo), label};
      };
      const HandleDrag h = with_handles(db.portrait_layout, f, to.row(r), moved, pinned);
      std::vector<Panel> row = {panel(f, "start"), panel(move_points(f, h.to, h.moved), "propagation off")};
      if (!db.propagation.empty())
        row.push_back(panel(db.propagation.propagate(f, h.to, h.moved, pinned), "propagation on"));
      row.push_back(panel(to.row(r), "target"));
      write_file_atomic(o->svg, panel_sheet({row}, {}, 320, true));
    }
    // The count is of what moved: a mouth corner given alone moves its other point too.
    const std::string with = handled.size() > moved.size() ? " (with the mouth corners' other points)" : "";
    std::printf("wrote %s: %ld portraits, %zu points moved%s, %zu pinned, propagation %s\n", o->out.c_str(),
                (long)out.rows(), handled.size(), with.c_str(), pinned.size(),
                o->off ? "off" : ("on (" + scope_name(db.propagation.options.scope) + ")").c_str());
  });
}

std::vector<MiddleNode> hierarchy_named(const std::string& nose) {
  if (nose == "lower") return default_hierarchy();
  if (nose == "upper")
    return {{"upper_face", {"left_eye", "left_brow", "right_eye", "right_brow", "nose"}},
            {"lower_face", {"upper_lip", "lower_lip"}}};
  throw InvalidInput("--nose: '" + nose + "' (want upper or lower)");
}

void cmd_propagate_eval(CLI::App& app) {
  auto* c = app.add_subcommand(
      "propagate-eval",
      "Measure motion propagation, leaving one take out: fit the hierarchy on the other takes, start from\n"
      "the neutral portrait, move one region's points to a held-out frame and report the mean 2D error (mm)\n"
      "of all the other points to that frame, with propagation on and off, per region");
  struct Opts {
    std::string db, markdown, nose = "lower", scope = "face";
    int stride = 10, leaf_k = kLeafComponents, mid_k = 10, root_k = 20;
    PropagationOptions po;
  };
  auto o = std::make_shared<Opts>();
  input(c->add_option("--db", o->db, "database file (its frames, takes and neutral portrait are used)")->required());
  c->add_option("--stride", o->stride, "use every N-th held-out frame")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--leaf-k", o->leaf_k, "components per leaf")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--mid-k", o->mid_k, "components per middle node")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--root-k", o->root_k, "components at the root")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--nose", o->nose, "middle node holding the nose: lower (lower face) or upper (upper face)")
      ->capture_default_str();
  c->add_option("--free-weight", o->po.free_weight, "weight of undragged points in a node's fit")->capture_default_str();
  c->add_option("--prior", o->po.prior, "scale of the coefficient prior")->capture_default_str();
  c->add_option("--bounded", o->po.bounded, "each node's coefficients stay within the data's captured extent (0/1)")
      ->capture_default_str();
  c->add_flag("--relative", o->po.relative,
              "fit each node's displacement from the start portrait, not the portrait minus its mean");
  c->add_option("--scope", o->scope,
                "how far a move spreads: face (the paper's Algorithm 1: how well the rest of the face is "
                "predicted), half, region")
      ->capture_default_str();
  output(c->add_option("--markdown", o->markdown, "also write the table to this file"));
  c->callback([o] {
    const Database db = open_database(o->db);
    o->po.scope = parse_scope(o->scope);
    o->po.one_sided = false;  // whole regions are moved; the measure is the paper's prediction
    const auto middle = hierarchy_named(o->nose);
    const auto rows = evaluate_propagation(db.frames, db.neutral_portrait, db.portrait_layout, o->stride, o->po,
                                           o->leaf_k, o->mid_k, o->root_k, middle);
    std::ostringstream md;
    char line[256];
    md << "| moved region | trials | off (mm) | on (mm) | on / off | root PCA only (mm) | others at data mean (mm) |\n"
       << "|---|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& r : rows) {
      std::snprintf(line, sizeof line, "| %s | %ld | %.2f | %.2f | %.2f | %.2f | %.2f |\n", r.region.c_str(),
                    r.trials, r.error_off_mm, r.error_on_mm, r.error_on_mm / r.error_off_mm, r.error_root_mm,
                    r.error_mean_mm);
      md << line;
    }
    // The variance each node keeps when fitted on every frame.
    const PropagationModel full = PropagationModel::fit(db.frames.portraits, db.portrait_layout, o->leaf_k, o->mid_k,
                                                        o->root_k, middle);
    md << "\n| node | points | components | variance kept |\n|---|---:|---:|---:|\n";
    for (const auto& n : full.nodes) {
      std::snprintf(line, sizeof line, "| %s | %zu | %d | %.2f%% |\n", n.name.c_str(), n.points.size(), n.pca.dims(),
                    100 * n.pca.variance_kept());
      md << line;
    }
    // The cost of one propagate call with the model fitted on every frame (one region moved).
    const auto t0 = std::chrono::steady_clock::now();
    long calls = 0;
    for (int i = 0; i < db.size(); i += std::max(1, db.size() / 300))
      for (const auto& n : full.nodes)
        if (n.children.empty()) {
          full.propagate(db.neutral_portrait, db.frames.portraits.row(i), n.points);  // out of line: not elided
          ++calls;
        }
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    std::snprintf(line, sizeof line, "\npropagate: %.0f µs per call (mean of %ld calls, one region moved)\n",
                  us / calls, calls);
    md << line;
    std::cout << md.str();
    if (!o->markdown.empty()) write_file_atomic(o->markdown, md.str());
  });
}

// The layout curves (and irises) that belong to a set of points.
std::set<std::string> curves_of(const Layout& L, const std::vector<int>& points) {
  std::set<std::string> curves;
  for (int p : points)
    if (!L.points[p].curve.empty()) curves.insert(L.points[p].curve);
  std::set<std::string> irises;
  for (const auto& c : curves) {
    if (c.rfind("eye_", 0) == 0) irises.insert("iris_" + c.substr(4));
    if (c == "lip_inner") irises.insert("mouth");  // the draw module's open-mouth fill
  }
  curves.insert(irises.begin(), irises.end());
  return curves;
}

// The strokes of one component placed with its centroid at `at` (cm), drawn by the draw module.
std::vector<Stroke> component_strokes(const Database& db, int cat, int j, const Eigen::Vector2d& at) {
  const ComponentCategory& c = db.library.categories[cat];
  const Eigen::RowVectorXd comp = db.library.centred(cat, j);
  Eigen::RowVectorXd P = db.neutral_portrait;
  for (size_t i = 0; i < c.points.size(); ++i) P.segment<2>(2 * c.points[i]) = comp.segment<2>(2 * i) + at.transpose();
  const std::set<std::string> keep = curves_of(db.portrait_layout, c.points);
  std::vector<Stroke> out;
  for (Stroke& s : feature_strokes(P, db.portrait_layout))
    if (keep.count(s.name)) out.push_back(std::move(s));
  return out;
}

// Components are numbered from 1 wherever a user sees them (the studio's tooltips, these files,
// assemble --pick), so a number read in one place is the number to type in another.
int component_number(int j) { return j + 1; }

std::string component_name(const ComponentCategory& c, int j) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "_%02d", component_number(j));
  return c.name + buf;
}

// How far the face follows a placed component: the studio's click from the neutral portrait
// (the part placed, its points pinned, nothing else placed), the solve its requery makes, and the
// distance of the posed face's own portrait (the ghost) to the assembled one over every point.
struct PlacedFit {
  double mean_mm = 0, max_mm = 0;
  int max_at = 0;  ///< the point farthest off
};
PlacedFit placed_fit(const Database& db, const PortraitSolver& solver, int cat, int j) {
  const Eigen::RowVectorXd p = db.library.place(db.neutral_portrait, cat, j, db.neutral_portrait, db.portrait_layout);
  const Match m = solver.solve(p, db.library.categories[cat].points);
  const Eigen::RowVectorXd own = solver.refiner().portrait_of_weights(m.expression.transpose());
  PlacedFit f;
  for (int i = 0; i < db.num_points(); ++i) {
    const double d = 10.0 * (own.segment<2>(2 * i) - p.segment<2>(2 * i)).norm();
    f.mean_mm += d / db.num_points();
    if (d > f.max_mm) f.max_mm = d, f.max_at = i;
  }
  return f;
}

void cmd_library(CLI::App& app) {
  auto* c = app.add_subcommand(
      "library",
      "Write the portrait component library (the paper's Section 5): every component as JSON and as an\n"
      "SVG thumbnail (CATEGORY_JJ, numbered from 1 as in the studio and in mien assemble --pick), plus a\n"
      "contact sheet of all of them (library.svg) and an index (library.json)");
  struct Opts {
    std::string db, out, data = default_data_dir();
    int size = 240;
    bool fit = false;
  };
  auto o = std::make_shared<Opts>();
  input(c->add_option("--db", o->db, "database file (mien build-db)")->required());
  // One SVG and one JSON per category, and library.svg, library.json.
  output_folder(c->add_option("--out", o->out, "output folder (created)")->required(), {"*.svg", "*.json"});
  c->add_option("--thumb-size", o->size, "thumbnail size, pixels")->capture_default_str()->check(CLI::Range(32, 4096));
  c->add_flag("--fit", o->fit,
              "also place every component on the neutral portrait as the studio's click does (its points "
              "pinned), pose the default face with the refine solver and report how far the posed face's own "
              "portrait (the studio's ghost) is from the assembled one: mean and max over the points, mm "
              "(printed as a table and written to library.json, with the point farthest off)");
  data_folder(c->add_option("--data", o->data, "data folder (face kit), for --fit")->capture_default_str());
  c->callback([o] {
    const Database db = load_with(o->db, false, true);
    const ComponentLibrary& lib = db.library;
    std::unique_ptr<FaceKit> kit;
    std::unique_ptr<PortraitSolver> solver;
    if (o->fit) {
      kit = std::make_unique<FaceKit>(load_kit(o->data));
      solver = std::make_unique<PortraitSolver>(db, *kit);  // the studio's solver, its defaults
    }
    create_folder(o->out);
    // One thumbnail box for every component: the largest component's extent plus a border.
    Eigen::Vector2d extent = Eigen::Vector2d::Zero();
    for (int k = 0; k < static_cast<int>(lib.categories.size()); ++k)
      for (int j = 0; j < lib.categories[k].centres.rows(); ++j) {
        const Eigen::AlignedBox2d b = stroke_bounds(component_strokes(db, k, j, Eigen::Vector2d::Zero()));
        extent = extent.cwiseMax(b.max().cwiseAbs()).cwiseMax(b.min().cwiseAbs());
      }
    const Eigen::Vector2d half = extent + Eigen::Vector2d::Constant(0.3);  // cm
    std::vector<std::vector<Panel>> rows;
    std::vector<std::string> titles;
    nlohmann::json index = nlohmann::json::array();
    std::vector<std::pair<std::string, PlacedFit>> fits;
    for (int k = 0; k < static_cast<int>(lib.categories.size()); ++k) {
      const ComponentCategory& cat = lib.categories[k];
      rows.emplace_back();
      titles.push_back(cat.name + " (" + std::to_string(cat.points.size()) + " points)");
      for (int j = 0; j < cat.centres.rows(); ++j) {
        const std::string name = component_name(cat, j);
        Drawing d;
        d.strokes = component_strokes(db, k, j, Eigen::Vector2d::Zero());
        d.bounds = Eigen::AlignedBox2d(-half, half);
        SvgOptions so;
        so.size = o->size;
        so.margin = 0;
        write_svg(o->out + "/" + name + ".svg", d, so);
        // JSON: the component's points, centred and as fitted (absolute, cm).
        const Eigen::RowVectorXd centred = lib.centred(k, j);
        nlohmann::json pts = nlohmann::json::array();
        for (size_t i = 0; i < cat.points.size(); ++i)
          pts.push_back({{"index", cat.points[i]},
                         {"name", db.portrait_layout.points[cat.points[i]].name},
                         {"x", centred(2 * i)},
                         {"y", centred(2 * i + 1)},
                         {"x_fitted", cat.centres(j, 2 * i)},
                         {"y_fitted", cat.centres(j, 2 * i + 1)}});
        nlohmann::json js = {{"category", cat.name}, {"component", component_number(j)}, {"regions", cat.regions},
                             {"frames", cat.counts[j]}, {"units", "cm"}, {"points", pts}};
        write_file_atomic(o->out + "/" + name + ".json", js.dump(2) + "\n");
        index.push_back({{"category", cat.name}, {"component", component_number(j)}, {"frames", cat.counts[j]},
                         {"json", name + ".json"}, {"svg", name + ".svg"}});
        if (solver) {
          const PlacedFit f = placed_fit(db, *solver, k, j);
          index.back()["posed_mean_mm"] = f.mean_mm;
          index.back()["posed_max_mm"] = f.max_mm;
          index.back()["posed_max_at"] = db.portrait_layout.points[f.max_at].name;
          fits.push_back({name, f});
        }
        rows.back().push_back({std::move(d.strokes), "#" + std::to_string(component_number(j)) + ": " + std::to_string(cat.counts[j]) + " frames"});
      }
    }
    write_file_atomic(o->out + "/library.svg", panel_sheet(rows, titles, 140));
    write_file_atomic(o->out + "/library.json", index.dump(2) + "\n");
    std::printf("wrote %s: %zu components (%zu categories), library.svg, library.json\n", o->out.c_str(), index.size(),
                rows.size());
    if (!fits.empty()) {
      // Issue 9's figure: after a click the posed face's own portrait is within 1 mm (mean).
      std::printf("\n| component | mean mm | max mm | farthest point |\n|---|---|---|---|\n");
      int within = 0;
      double worst = 0;
      for (const auto& [name, f] : fits) {
        std::printf("| %s | %.2f | %.2f | %s |\n", name.c_str(), f.mean_mm, f.max_mm,
                    db.portrait_layout.points[f.max_at].name.c_str());
        within += f.mean_mm < 1.0;
        worst = std::max(worst, f.mean_mm);
      }
      std::printf("\n%d of %zu components within 1 mm (mean); the worst %.2f mm\n", within, fits.size(), worst);
    }
  });
}

void cmd_assemble(CLI::App& app) {
  auto* c = app.add_subcommand(
      "assemble",
      "Assemble portraits from library components: each --pick CATEGORY=J replaces that category's points\n"
      "with component J, placed as the studio's click places it: by its own anchors and scaled to the\n"
      "face (an eye area by its eye corners, the mouth by its corners, centred under the nose and never\n"
      "over it); the rest of the portrait is kept. Pose the result with mien solve or mien pose.\n"
      "Components are numbered from 1, as the studio's library panel and mien library (CATEGORY_JJ.svg)\n"
      "number them.");
  struct Opts {
    std::string db, from, out;
    std::vector<std::string> picks;
  };
  auto o = std::make_shared<Opts>();
  input(c->add_option("--db", o->db, "database file (mien build-db)")->required());
  input(c->add_option("--portraits", o->from, "portrait CSV to start from (default: the neutral portrait)"));
  c->add_option("--pick", o->picks,
                "CATEGORY=J: left_eye_area, right_eye_area or mouth, J from 1 (as numbered in the studio and by "
                "mien library; repeatable)")
      ->required();
  output(c->add_option("--out", o->out, "portrait CSV to write")->required());
  c->callback([o] {
    const Database db = load_with(o->db, false, true);
    Eigen::MatrixXd P = o->from.empty() ? Eigen::MatrixXd(db.neutral_portrait) : read_checked(o->from, db);
    for (const std::string& pick : o->picks) {
      const auto eq = pick.find('=');
      const int cat = eq == std::string::npos ? -1 : db.library.find(pick.substr(0, eq));
      if (cat < 0) {  // say which categories this database has (what to write instead)
        std::string known;
        for (const ComponentCategory& k : db.library.categories) known += (known.empty() ? "" : ", ") + k.name;
        throw InvalidInput("--pick: '" + pick + "' is not CATEGORY=J with a category of this database (" +
                           (known.empty() ? std::string("it has no library") : known) + ")");
      }
      const std::vector<int> j = parse_int_list(pick.substr(eq + 1), "--pick");
      if (j.size() != 1) throw InvalidInput("--pick: '" + pick + "' needs one component number");
      const ComponentCategory& category = db.library.categories[cat];
      const int n = static_cast<int>(category.centres.rows());
      if (j[0] < 1 || j[0] > n)
        throw InvalidInput("--pick: '" + pick + "': " + category.name + " components are numbered 1.." +
                           std::to_string(n) + " (as in the studio and mien library), not " + std::to_string(j[0]));
      for (Eigen::Index r = 0; r < P.rows(); ++r)
        P.row(r) = db.library.place(P.row(r), cat, j[0] - 1, db.neutral_portrait, db.portrait_layout);
    }
    write_portraits(o->out, P);
    std::printf("wrote %s: %ld portraits, %zu components placed\n", o->out.c_str(), (long)P.rows(), o->picks.size());
  });
}

}  // namespace

void register_edit(CLI::App& app) {
  cmd_propagate(app);
  cmd_propagate_eval(app);
  cmd_library(app);
  cmd_assemble(app);
}

}  // namespace mien::cli
