// The engine's subcommands: build-db, portrait, solve, pose, info, demo.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "character.h"
#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"
#include "mien/anim/export.h"
#include "mien/io/file.h"
#include "mien/io/obj.h"
#include "mien/io/portrait_csv.h"
#include "mien/poser/poser.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"

namespace mien::cli {
namespace fs = std::filesystem;

namespace {

struct Common {
  std::string data = default_data_dir();
  void add(CLI::App* c) { data_folder(c->add_option("--data", data, "data folder (face kit, takes)")->capture_default_str()); }
};

std::string solver_help() {
  return "paper (the K=3 inverse-distance blend of the nearest frames) or refine (default: blendshape "
         "weights fitted to the whole portrait, pulled toward that blend; 52% lower error held out, see docs/ACCURACY.md)";
}

std::string deformer_help() {
  return "markers (the paper's feature-point deformation driven by the blended markers) or "
         "blendshapes (the blended source weights on each face's identity; default: more accurate, "
         "see docs/ACCURACY.md)";
}

// The portrait layout's regions are the propagation hierarchy's leaves: a layout whose regions are
// not those (another face's layout, a renamed region) would fail deep in the fit with no file named.
void check_hierarchy_regions(const Layout& p) {
  const std::vector<std::string> have = p.regions();
  std::vector<std::string> want;
  std::string listed;
  for (const MiddleNode& n : default_hierarchy())
    for (const std::string& r : n.regions) want.push_back(r), listed += (listed.empty() ? "" : ", ") + r;
  for (const std::string& r : want)
    if (std::find(have.begin(), have.end(), r) == have.end())
      throw InvalidInput(p.name + ": the portrait layout has no region '" + r + "' (the propagation hierarchy needs " +
                         listed + ")");
  for (const std::string& r : have)
    if (std::find(want.begin(), want.end(), r) == want.end())
      throw InvalidInput(p.name + ": region '" + r + "' is not one of the propagation hierarchy's (" + listed + ")");
}

void cmd_build_db(CLI::App& app) {
  auto* c = app.add_subcommand("build-db", "Build the motion database from Live Link Face takes");
  auto o = std::make_shared<Common>();
  auto takes = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  auto k = std::make_shared<int>(kDefaultPcaDims);
  auto ml = std::make_shared<std::string>(), pl = std::make_shared<std::string>();
  o->add(c);
  input(c->add_option("--takes", *takes, "Live Link Face CSV takes (.csv or .csv.gz; default: every take in DATA)"));
  output(c->add_option("--out", *out, "database file to write")->required());
  c->add_option("--pca-dims", *k,
                "PCA dimension k of the search space, 1 to twice the portrait's points (0: the smallest k keeping "
                "95% of the variance)")
      ->capture_default_str();
  input(c->add_option("--markers-layout", *ml, "marker layout CSV (default layouts/markers.csv)"));
  input(c->add_option("--portrait-layout", *pl, "portrait layout CSV (default layouts/portrait.csv)"));
  implicit_paths(c, [=](std::vector<NamedPath>& in, std::vector<NamedPath>&) { default_layout_inputs(in, *ml, *pl); });
  c->callback([=] {
    const auto t0 = std::chrono::steady_clock::now();
    const auto paths = takes->empty() ? default_takes(o->data) : *takes;
    // Everything the options and layouts decide is checked before the face kit loads (seconds).
    const Layout m = marker_layout(*ml), p = portrait_layout(*pl);
    check_hierarchy_regions(p);
    if (*k < 0 || *k > 2 * p.size())
      throw InvalidInput("build-db: --pca-dims " + std::to_string(*k) + ": give 1.." + std::to_string(2 * p.size()) +
                         " (twice the " + std::to_string(p.size()) + " portrait points of " + p.name +
                         ") or 0 (the smallest k keeping 95% of the variance)");
    const FaceKit kit = load_kit(o->data);
    m.check_vertices(kit.num_vertices());  // named by file and line, before the takes are read
    p.check_vertices(kit.num_vertices());
    const MotionFrames frames = frames_of_takes(kit, m, p, paths);
    const Database db = build_database(kit, m, p, frames, {*k});
    save_database(*out, db);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("wrote %s: %d frames from %zu take%s, PCA %d dims%s (%.2f%% variance), %.1f s\n", out->c_str(),
                db.size(), paths.size(), paths.size() == 1 ? "" : "s", db.pca.dims(), *k == 0 ? " (--pca-dims 0: the fewest keeping 95%)" : "",
                100 * db.pca.variance_kept(), s);
  });
}

void cmd_portrait(CLI::App& app) {
  auto* c = app.add_subcommand("portrait", "Write the exact portraits of the default face driven by a take");
  auto o = std::make_shared<Common>();
  auto take = std::make_shared<std::string>(), out = std::make_shared<std::string>(), pl = std::make_shared<std::string>();
  o->add(c);
  input(c->add_option("--weights", *take, "Live Link Face CSV take")->required());
  output(c->add_option("--out", *out, "portrait CSV to write (x0,y0,…, one valid frame a row, cm)")->required());
  input(c->add_option("--portrait-layout", *pl, "portrait layout CSV (default layouts/portrait.csv)"));
  implicit_paths(c, [=](std::vector<NamedPath>& in, std::vector<NamedPath>&) { default_layout_inputs(in, "", *pl); });
  c->callback([=] {
    const Take t = read_take(*take);
    const FaceKit kit = load_kit(o->data);
    const Eigen::MatrixXd P = portraits_from_take(kit, portrait_layout(*pl), t);
    write_portraits(*out, P);
    std::printf("wrote %s: %ld portraits of %ld points (%d drop-outs skipped)\n", out->c_str(), (long)P.rows(),
                (long)P.cols() / 2, t.dropouts);
  });
}

void cmd_solve(CLI::App& app) {
  auto* c = app.add_subcommand("solve", "Pose the default face for every portrait of a CSV");
  auto o = std::make_shared<Common>();
  auto db_path = std::make_shared<std::string>(), in = std::make_shared<std::string>();
  auto out_v = std::make_shared<std::string>(), out_w = std::make_shared<std::string>();
  auto deformer = std::make_shared<std::string>("blendshapes");
  auto solver = std::make_shared<std::string>("refine");
  auto K = std::make_shared<int>(3);
  auto face = std::make_shared<std::string>();
  o->add(c);
  c->add_option("--solver", *solver, solver_help())->capture_default_str();
  input(c->add_option("--db", *db_path, "database file (mien build-db)")->required());
  input(c->add_option("--portraits", *in, "portrait CSV (x0,y0,…)")->required());
  input(c->add_option("--face", *face, "pose this character (a .glb from mien rig) instead of the default face"));
  output(c->add_option("--out-vertices", *out_v, "raw float32 [rows][26719][3] vertices, cm (with --face: the character's "
                                                 "vertices in its mesh file's order, units and frame)"));
  output(c->add_option("--out-weights", *out_w, "blended ARKit weights as Live Link Face CSV"));
  c->add_option("--deformer", *deformer, deformer_help())->capture_default_str();
  c->add_option("-K,--neighbors", *K, "nearest frames to blend")->capture_default_str()->check(CLI::Range(1, 64));
  c->callback([=] {
    if (out_v->empty() && out_w->empty()) throw InvalidInput("solve: give --out-vertices and/or --out-weights");
    const DeformerKind kind = parse_deformer(*deformer);
    const SolverKind solver_kind = parse_solver(*solver);
    const Database db = open_database(*db_path);
    const Eigen::MatrixXd P = portraits_for(db, *in);
    const FaceKit kit = load_kit(o->data);
    Poser poser(db, kit);
    Character ch;
    if (face->empty()) poser.add_face("default");
    else ch = load_face_file(*face, kit), poser.add_rig(std::make_shared<FaceRig>(ch.rig));
    RefineOptions ro;
    ro.K = *K;
    const PortraitSolver solver(db, kit, solver_kind, ro);
    Eigen::MatrixXd W(P.rows(), db.weight_names.size());
    int far = 0;
    // Poses are streamed into the (atomic) vertex file as they are solved, never all held.
    auto solve_all = [&](std::ostream* vertices) {
      for (Eigen::Index r = 0; r < P.rows(); ++r) {
        const Match m = solver.solve(P.row(r));
        far += m.far;
        W.row(r) = m.expression;
        if (vertices)
          write_vertices_f32_row(*vertices, face->empty() ? poser.posed(0, m, kind) : ch.to_source(poser.posed(0, m, kind)));
        if (r % 100 == 99 || r + 1 == P.rows()) progress("solve", r + 1, P.rows());
      }
    };
    if (!out_v->empty())
      write_file_atomic(*out_v, [&](std::ostream& o) { solve_all(&o); });
    else
      solve_all(nullptr);
    if (!out_w->empty()) write_livelink(*out_w, arkit_from_ict(W, db.weight_names));
    std::printf("solved %ld portraits (%d far from the database); wrote %s%s%s\n", (long)P.rows(), far, out_v->c_str(),
                !out_v->empty() && !out_w->empty() ? " and " : "", out_w->c_str());
  });
}

void cmd_pose(CLI::App& app) {
  auto* c = app.add_subcommand("pose", "Write OBJs of every face posed for one portrait");
  auto o = std::make_shared<Common>();
  auto db_path = std::make_shared<std::string>(), in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  auto row = std::make_shared<int>(0), faces = std::make_shared<int>(1);
  auto seed = std::make_shared<unsigned>(1);
  auto ids = std::make_shared<std::vector<std::string>>();
  auto deformer = std::make_shared<std::string>("blendshapes");
  auto solver = std::make_shared<std::string>("refine");
  auto face = std::make_shared<std::string>();
  o->add(c);
  input(c->add_option("--db", *db_path, "database file")->required());
  input(c->add_option("--portrait", *in, "portrait CSV")->required());
  input(c->add_option("--face", *face, "also pose this character (a .glb from mien rig); its OBJ is in its file's units and frame"));
  c->add_option("--solver", *solver, solver_help())->capture_default_str();
  c->add_option("--row", *row, "which row of the CSV")->capture_default_str();
  // The OBJs (face0.obj …, the character's) and the kit's material file.
  output_folder(c->add_option("--out", *out, "output folder (created)")->required(), {"*.obj", "*.mtl"});
  c->add_option("--faces", *faces, "faces: the default face plus N-1 random identities")->capture_default_str()->check(CLI::Range(1, 64));
  c->add_option("--seed", *seed, "seed of the random identities")->capture_default_str();
  c->add_option("--identity", *ids, "explicit identity coefficients c0,c1,… (repeat for more faces; replaces --faces)");
  c->add_option("--deformer", *deformer, deformer_help())->capture_default_str();
  c->callback([=] {
    const DeformerKind kind = parse_deformer(*deformer);
    const SolverKind solver_kind = parse_solver(*solver);
    const Database db = open_database(*db_path);
    const Eigen::MatrixXd P = portraits_for(db, *in);
    if (*row < 0 || *row >= P.rows()) throw InvalidInput(*in + ": no row " + std::to_string(*row) + " (its rows: 0 to " + std::to_string(P.rows() - 1) + ")");
    // A bad --identity number is said before the face kit loads (seconds).
    std::vector<std::vector<double>> id_values;
    for (const std::string& text : *ids) id_values.push_back(parse_double_list(text, "--identity"));
    const FaceKit kit = load_kit(o->data);
    Poser poser(db, kit);
    if (!ids->empty()) {
      for (size_t i = 0; i < ids->size(); ++i) {
        const auto& v = id_values[i];
        if (static_cast<int>(v.size()) > kit.num_identities())
          throw InvalidInput("--identity: " + std::to_string(v.size()) + " coefficients, the kit has " +
                             std::to_string(kit.num_identities()));
        poser.add_face("face" + std::to_string(i), Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()));
      }
    } else {
      poser.add_face("face0");
      for (int i = 1; i < *faces; ++i)
        poser.add_face("face" + std::to_string(i), random_identity(kit.num_identities(), *seed + i));
    }
    Character ch;
    if (!face->empty()) {
      ch = load_face_file(*face, kit);
      ch.rig.name = fs::path(*face).stem().string();
      poser.add_rig(std::make_shared<FaceRig>(ch.rig));
    }
    // The kit's faces as the studio shows them (no overlay shells over the eyes), their own MTL.
    const Mesh shown = kit_obj_as_shown(kit.neutral(), kKitShownMtl);
    const auto is_character = [&](size_t i) { return !face->empty() && i + 1 == poser.faces().size(); };
    // Everything that can be refused is, before anything is written (or solved).
    refuse_foreign_mtl(*out + "/" + kKitShownMtl, "face0.obj");
    if (!face->empty())
      for (size_t i = 0; i + 1 < poser.faces().size(); ++i)
        if (poser.faces()[i].name == ch.rig.name)
          throw InvalidInput("--face " + *face + ": its OBJ would be " + ch.rig.name + ".obj, as the kit's face " +
                             std::to_string(i) + "'s is; rename the file");
    for (size_t i = 0; i < poser.faces().size(); ++i) {
      const std::string mtl =
          check_obj_writable(*out + "/" + poser.faces()[i].name + ".obj", is_character(i) ? poser.faces()[i].mesh() : shown);
      // The character's own materials would replace the kit faces' (a character named mien_face).
      if (is_character(i) && fs::path(mtl).filename() == kKitShownMtl)
        throw InvalidInput("--face " + *face + ": its materials would be " + kKitShownMtl +
                           ", the kit's faces'; rename the file");
    }
    const Match m = PortraitSolver(db, kit, solver_kind).solve(P.row(*row));
    poser.pose(m, kind);
    create_folder(*out);
    write_file_atomic(*out + "/" + kKitShownMtl, kit_mtl_as_shown(shown));
    for (size_t i = 0; i < poser.faces().size(); ++i) {
      const Face& f = poser.faces()[i];
      const bool character = is_character(i);  // in its own file's frame
      write_obj(*out + "/" + f.name + ".obj", character ? f.mesh() : shown, character ? ch.to_source(f.posed) : f.posed);
    }
    std::printf("wrote %zu face%s to %s; frames", poser.faces().size(), poser.faces().size() == 1 ? "" : "s", out->c_str());
    for (size_t j = 0; j < m.frames.size(); ++j)
      std::printf(" %s#%d (%.2f)", db.frames.take_names[db.frames.take[m.frames[j]]].c_str(),
                  db.frames.frame[m.frames[j]], m.weights[j]);
    std::printf("%s\n", m.far ? "; WARNING: far from anything in the database" : "");
  });
}

void cmd_info(CLI::App& app) {
  auto* c = app.add_subcommand("info", "Say what a database holds");
  auto path = std::make_shared<std::string>();
  input(c->add_option("DB", *path, "database file (mien build-db)")->required());
  c->callback([=] {
    const Database db = open_database(*path);
    std::printf("%s\n  frames: %d from %zu takes\n", path->c_str(), db.size(), db.frames.take_names.size());
    for (size_t t = 0; t < db.frames.take_names.size(); ++t) {
      const long n = std::count(db.frames.take.begin(), db.frames.take.end(), static_cast<int>(t));
      std::printf("    %-16s %ld frames\n", db.frames.take_names[t].c_str(), n);
    }
    std::printf("  markers: %d   portrait points: %d   source weights: %zu\n", db.marker_layout.size(),
                db.num_points(), db.weight_names.size());
    std::printf("  search space: PCA %ld -> %d dims, %.2f%% of variance\n", (long)db.pca.basis.rows(),
                db.pca.dims(), 100 * db.pca.variance_kept());
    std::printf("  far warning when a point is more than %.3f cm from the nearest frame\n", db.far_distance);
    if (!db.propagation.empty())
      std::printf("  propagation format %u%s\n", db.propagation.format,
                  db.propagation.format < kPropagationFormat ? (" (this mien writes " + std::to_string(kPropagationFormat) + ")").c_str() : "");
    for (const auto& n : db.propagation.nodes)
      std::printf("  propagation node %-10s %2zu points, %2d components, %.2f%% of variance\n", n.name.c_str(),
                  n.points.size(), n.pca.dims(), 100 * n.pca.variance_kept());
    for (const auto& c : db.library.categories)
      std::printf("  library %-14s %2zu points, %ld components\n", c.name.c_str(), c.points.size(), (long)c.centres.rows());
    for (const auto& [name, bytes] : db.sections) std::printf("  section %s: %zu bytes\n", name.c_str(), bytes.size());
  });
}

// Picks the frames of a take where a weight is largest: a quick tour of real expressions.
int frame_with_max(const Database& db, const std::string& shape) {
  const auto it = std::find(db.weight_names.begin(), db.weight_names.end(), shape);
  if (it == db.weight_names.end()) return 0;
  Eigen::Index best;
  db.frames.weights.col(it - db.weight_names.begin()).maxCoeff(&best);
  return static_cast<int>(best);
}

void cmd_demo(CLI::App& app) {
  auto* c = app.add_subcommand("demo", "Build the default database and pose a few real frames (OBJ + portrait CSV)");
  auto o = std::make_shared<Common>();
  auto out = std::make_shared<std::string>("out/demo");
  o->add(c);
  // Its own database (mien.db, built once and then reused on purpose; built again when an older
  // mien wrote it), portraits and OBJs.
  output_folder(c->add_option("--out", *out, "output folder")->capture_default_str(), {"*.obj", "*.mtl", "portraits.csv", "mien.db"});
  implicit_paths(c, [=](std::vector<NamedPath>& in, std::vector<NamedPath>&) { default_layout_inputs(in, "", ""); });
  c->callback([=] {
    refuse_foreign_mtl(*out + "/" + kKitShownMtl, "its OBJs");
    create_folder(*out);
    const std::string db_path = *out + "/mien.db";
    const FaceKit kit = load_kit(o->data);
    Database db;
    bool reuse = false;
    if (fs::exists(db_path)) {
      db = load_database(db_path);
      // demo's own database, reused; one an older mien wrote is built again (as the studio's default)
      reuse = db.propagation.format >= kPropagationFormat;
      if (reuse)
        std::cerr << "using " << db_path << "\n";
      else
        std::cerr << older_propagation_format(db_path, db.propagation.format) << "; building it again\n";
    }
    if (!reuse) {
      const Layout m = marker_layout(), p = portrait_layout();
      db = build_database(kit, m, p, frames_of_takes(kit, m, p, default_takes(o->data)));
      save_database(db_path, db);
      std::cerr << "built " << db_path << "\n";
    }
    Poser poser(db, kit);
    poser.add_face("default");
    poser.add_face("identity", random_identity(kit.num_identities(), 3));
    const std::vector<std::pair<std::string, int>> shots = {
        {"neutral", -1}, {"smile", frame_with_max(db, "mouthSmile_L")}, {"jaw-open", frame_with_max(db, "jawOpen")},
        {"brows-up", frame_with_max(db, "browInnerUp_L")}};
    Eigen::MatrixXd P(shots.size(), 2 * db.num_points());
    for (size_t s = 0; s < shots.size(); ++s)
      P.row(s) = shots[s].second < 0 ? db.neutral_portrait : db.frames.portraits.row(shots[s].second);
    write_portraits(*out + "/portraits.csv", P);
    const Mesh shown = kit_obj_as_shown(kit.neutral(), kKitShownMtl);
    write_file_atomic(*out + "/" + kKitShownMtl, kit_mtl_as_shown(shown));
    for (size_t s = 0; s < shots.size(); ++s) {
      const Match m = match_portrait(db, P.row(s));
      poser.pose(m, DeformerKind::Blendshapes);
      for (const Face& f : poser.faces())
        write_obj(*out + "/" + shots[s].first + "-" + f.name + ".obj", shown, f.posed);
      std::printf("%-9s -> %s-*.obj (nearest frame %s#%d)\n", shots[s].first.c_str(), shots[s].first.c_str(),
                  db.frames.take_names[db.frames.take[m.frames[0]]].c_str(), db.frames.frame[m.frames[0]]);
    }
    std::printf("wrote %s (portraits.csv, OBJs); database %s\n", out->c_str(), db_path.c_str());
  });
}

}  // namespace

void register_engine(CLI::App& app) {
  cmd_build_db(app);
  cmd_portrait(app);
  cmd_solve(app);
  cmd_pose(app);
  cmd_info(app);
  cmd_demo(app);
}

}  // namespace mien::cli
