// Characters: `mien rig` (a head mesh → a rigged .glb) and `mien apply` (ARKit weights → the
// character's vertices in its own file's order, units and frame).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <unistd.h>

#include "character.h"
#include "commands.h"
#include "common.h"
#include "mien/character/rig.h"
#include "mien/core/errors.h"
#include "mien/import/import.h"
#include "mien/import/rig_file.h"
#include "mien/io/file.h"
#include "mien/draw/render.h"
#include "mien/io/portrait_csv.h"
#include "mien/landmarks/landmarks.h"
#include "mien/landmarks/mesh_landmarks.h"

namespace mien::cli {
namespace fs = std::filesystem;

Character load_face_file(const std::string& path, const FaceKit& kit) {
  Character c = load_character(path, kit.expression_names());
  std::cerr << path << ": " << c.rig.num_vertices() << " vertices, " << c.method << " character ("
            << c.frame.reason << ")\n";
  return c;
}

namespace {

/// The area of a frontal picture of a character: its portrait points with a margin (the face
/// of a full body, not the body), else the whole rest mesh.
Eigen::AlignedBox2d face_box(const Character& ch) {
  Eigen::AlignedBox2d box;
  if (!ch.rig.portrait.empty()) {
    const Eigen::RowVectorXd P = ch.rig.portrait_row(ch.rig.rest());
    for (Eigen::Index i = 0; i + 1 < P.size(); i += 2) box.extend(Eigen::Vector2d(P(i), P(i + 1)));
    const Eigen::Vector2d pad(0.45 * box.sizes().x(), 0.6 * box.sizes().y());
    box = Eigen::AlignedBox2d(box.min() - pad, box.max() + pad);
  } else {
    for (Eigen::Index i = 0; i < ch.rig.rest().rows(); ++i) box.extend(ch.rig.rest().row(i).head<2>().transpose());
  }
  return box;
}

void add_frame_options(CLI::App* c, FrameOptions& f) {
  c->add_option("--units", f.units, "the file's units: m, dm, cm, mm, in, or auto (file metadata, else the power of ten "
                                    "that makes a head 25 cm or a body 170 cm tall)")->capture_default_str();
  c->add_option("--up", f.up, "up axis (where the top of the head points): y, z, -y, -z, x, -x, or auto (file metadata, else z\n"
                              "only when far tallest along z; with no --up / --facing a head found in no frame is looked\n"
                              "for in all 24 axis-aligned orientations)")->capture_default_str();
  c->add_option("--facing", f.facing, "the way the face looks: +z (glTF's front), -z, +x, -x, or auto (the nose's side, else where a render finds the face)")
      ->capture_default_str();
}

void cmd_rig(CLI::App& app) {
  auto* c = app.add_subcommand("rig", "Rig a head mesh with the 53 expressions: a .glb with 52 ARKit morph targets");
  c->footer(
      "A mesh whose morph targets already are ARKit blendshapes (camelCase, PascalCase, _L/_R, Left/Right,\n"
      "prefixes such as blendShape1. or A01_) is driven by its own shapes. Any other head is fitted:\n"
      "68 landmarks (automatic, or --landmarks), a similarity, non-rigid ICP, deformation transfer.\n"
      "Reads .obj, .glb/.gltf, and .fbx/.dae/.ply/… (assimp). A full body is cut to its head.");
  auto mesh = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  auto landmarks = std::make_shared<std::string>();
  auto data = std::make_shared<std::string>(default_data_dir());
  auto frame = std::make_shared<FrameOptions>();
  auto limits = std::make_shared<ImportLimits>();
  auto force_fit = std::make_shared<bool>(false);
  input(c->add_option("--mesh", *mesh, "head mesh (.obj .glb .gltf .fbx .dae .ply …)")->required());
  output(c->add_option("--out", *out, "rigged character to write (.glb)")->required());
  input(c->add_option("--landmarks", *landmarks, "68 landmarks (CSV: vertex ids, or x,y,z in the file's units and frame)"));
  c->add_flag("--fit", *force_fit, "fit even when the mesh has ARKit blendshapes of its own");
  c->add_option("--max-vertices", limits->max_vertices, "refuse meshes with more vertices")->capture_default_str();
  data_folder(c->add_option("--data", *data, "data folder (face kit)")->capture_default_str());
  add_frame_options(c, *frame);
  c->callback([=] {
    if (!has_extension(*out, ".glb")) throw InvalidInput(*out + ": the rig is written as glTF binary: give a .glb name");
    const auto t0 = std::chrono::steady_clock::now();
    SourceMesh source = read_mesh(*mesh, *limits);  // a bad file is refused before the kit loads
    const FaceKit kit = load_kit(*data);
    RigFileOptions opt;
    opt.frame = *frame;
    opt.limits = *limits;
    opt.force_fit = *force_fit;
    opt.landmarks_file = *landmarks;
    // No frame asked for, or auto: a head facing away or sideways, or Z-up unsaid, is looked for
    // too. auto's guess from the geometry is tried first; it can be wrong (the ICT head's dense
    // face and mouth pull the centroid forward, so the back of the skull looks like the nose).
    opt.try_orientations = (c->count("--up") == 0 || frame->up == "auto") &&
                           (c->count("--facing") == 0 || frame->facing == "auto");
    RiggedFile r;
    auto shown = std::make_shared<long>(-1);  // the progress line's last percentage (tty: no newline yet)
    const auto end_line = [shown] {
      if (*shown >= 0 && *shown < 100 && isatty(2)) std::fprintf(stderr, "\n");
    };
    try {
      r = rig_mesh(std::move(source), kit, facekit_dir(*data), marker_layout(), portrait_layout(),
                   default_mesh_landmark_callback(), opt, [shown](const std::string& stage, double f) {
                     *shown = static_cast<long>(100 * f);
                     progress("rigging (" + stage + ")", *shown, 100);
                     return true;
                   });
    } catch (const NoFaceFound& e) {
      end_line();
      if (!landmarks->empty()) throw;
      throw NoFaceFound(std::string(e.what()) + "; give 68 landmarks with --landmarks L.csv");
    } catch (...) {
      end_line();
      throw;
    }
    end_line();
    const SourceMesh& src = r.source;
    const Character& ch = r.character;
    std::cerr << *mesh << ": " << src.mesh.V.rows() << " vertices, " << src.mesh.num_faces() << " faces, "
              << src.parts.size() << " parts, " << src.morphs.size() << " morph targets; " << ch.frame.reason << "\n";
    for (const auto& p : src.parts)
      std::cerr << "  part " << p.name << " (" << part_kind_name(p.kind) << "): " << p.num_faces << " faces\n";
    if (!src.morphs.empty() && !r.match.is_arkit_rig()) {
      std::cerr << "  " << r.match.covered << " of " << kit.expression_names().size()
                << " kit expressions found among the morph targets, e.g. not recognised:";
      for (size_t i = 0; i < std::min<size_t>(5, r.match.ignored.size()); ++i) std::cerr << " '" << r.match.ignored[i] << "'";
      std::cerr << "\n";
    }
    if (ch.method == "blendshapes")
      std::cerr << *mesh << ": driven by its own ARKit blendshapes (" << r.match.covered << " of "
                << kit.expression_names().size() << " kit expressions)\n";
    else
      std::fprintf(stderr, "fit: landmarks %.2f mm rms, surface %.2f mm mean, %.0f%% of the head covered, %.1f s\n",
                   10 * r.residuals.landmark_rms, 10 * r.residuals.surface_mean, 100 * r.residuals.coverage,
                   r.residuals.seconds);
    write_character(*out, ch, src.mesh);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("wrote %s: %d vertices, 52 ARKit morph targets (%s), %.1f s\n", out->c_str(), ch.rig.num_vertices(),
                ch.method.c_str(), s);
  });
}

void cmd_apply(CLI::App& app) {
  auto* c = app.add_subcommand("apply", "Drive a rigged character with ARKit weights (a Live Link Face CSV)");
  auto face = std::make_shared<std::string>(), take = std::make_shared<std::string>(), out_v = std::make_shared<std::string>();
  auto data = std::make_shared<std::string>(default_data_dir());
  input(c->add_option("--face", *face, "rigged character (.glb from mien rig, or a mesh with ARKit blendshapes)")->required());
  input(c->add_option("--weights", *take, "Live Link Face CSV take")->required());
  output(c->add_option("--out-vertices", *out_v,
                "raw float32 [frames][#V][3]: the vertices of the mesh given to mien rig, in its order, units and frame")
      ->required());
  auto png_dir = std::make_shared<std::string>();
  auto png_width = std::make_shared<int>(480);
  output_folder(c->add_option("--out-png", *png_dir,
                              "also render each frame frontally (CPU, shaded) as DIR/frame_00000.png …, framed on the face"),
                {"frame_*.png"});
  c->add_option("--png-width", *png_width, "width of those images in pixels")->check(CLI::Range(64, 4096))->capture_default_str();
  data_folder(c->add_option("--data", *data, "data folder (face kit)")->capture_default_str());
  c->callback([=] {
    if (!png_dir->empty()) create_folder(*png_dir);
    const Take t = read_take(*take);
    const FaceKit kit = load_kit(*data);
    const Character ch = load_face_file(*face, kit);
    const Eigen::MatrixXd W = ict_from_arkit(t.weights, kit.expression_names());
    std::vector<Eigen::MatrixXd> poses;
    poses.reserve(W.rows());
    for (Eigen::Index r = 0; r < W.rows(); ++r) {
      Eigen::MatrixXd V = ch.rig.rest();
      ch.rig.expressions->add_to(V, W.row(r).transpose());
      poses.push_back(ch.to_source(V));
    }
    write_vertices_f32(*out_v, poses);
    std::printf("wrote %s: %ld frame%s of %d vertices\n", out_v->c_str(), (long)W.rows(), W.rows() == 1 ? "" : "s",
                ch.rig.num_vertices());
    if (!png_dir->empty()) {
      const Eigen::AlignedBox2d box = face_box(ch);
      const double pixel = box.sizes().x() / *png_width;
      const Eigen::MatrixXi F = ch.rig.mesh.triangles();
      for (Eigen::Index r = 0; r < W.rows(); ++r) {
        Eigen::MatrixXd V = ch.rig.rest();
        ch.rig.expressions->add_to(V, W.row(r).transpose());
        char name[32];
        std::snprintf(name, sizeof name, "/frame_%05ld.png", static_cast<long>(r));
        write_png(*png_dir + name, render_shaded(V, F, Eigen::MatrixXd(), box, pixel).color);
        progress("rendering", r + 1, W.rows());
      }
      std::fprintf(stderr, "\n");
      std::printf("wrote %ld images to %s\n", static_cast<long>(W.rows()), png_dir->c_str());
    }
  });
}

}  // namespace

void register_character(CLI::App& app) {
  cmd_rig(app);
  cmd_apply(app);
}

}  // namespace mien::cli
