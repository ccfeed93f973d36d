// mien photo: pose from a photo (dlib's 68 landmarks → head pose, identity and expression
// fitted jointly → weights, portrait, OBJs), for one image or a folder of frames; and
// mien photo-layout, which snaps layouts/landmarks68.csv to where dlib finds each landmark.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"
#include "mien/io/obj.h"
#include "mien/io/portrait_csv.h"
#include "mien/landmarks/landmarks.h"
#include "mien/photo/eye_state.h"
#include "mien/photo/face_image.h"
#include "mien/photo/photo.h"

namespace mien::cli {
namespace fs = std::filesystem;
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::string landmark_layout_path() { return default_layout_dir() + "/landmarks68.csv"; }

// A filled square dot of radius r on an image.
void dot(RgbImage& im, double x, double y, int r, std::uint8_t R, std::uint8_t G, std::uint8_t B) {
  const int cx = static_cast<int>(std::lround(x)), cy = static_cast<int>(std::lround(y));
  for (int yy = cy - r; yy <= cy + r; ++yy)
    for (int xx = cx - r; xx <= cx + r; ++xx)
      if (xx >= 0 && yy >= 0 && xx < im.width && yy < im.height) {
        std::uint8_t* p = im.at(xx, yy);
        p[0] = R, p[1] = G, p[2] = B;
      }
}

// The photo with detected (green) and fitted (red) points, beside a render of the default
// face with the fitted weights, same height.
RgbImage overlay(const RgbImage& photo, const PhotoFit& fit, const FaceKit& kit, const Eigen::MatrixXd& albedo,
                 const Eigen::MatrixXi& tris) {
  RgbImage left = photo;
  const int r = std::max(1, photo.height / 300);
  for (int i = 0; i < 68; ++i) {
    dot(left, fit.detected(i, 0), fit.detected(i, 1), r, 40, 230, 40);
    dot(left, fit.fitted(i, 0), fit.fitted(i, 1), r, 240, 40, 40);
  }
  const int h = photo.height, w = std::max(16, h * 3 / 4);
  const FaceRender face = render_face(kit.pose(kit.neutral().V, fit.weights), tris, albedo, w, std::max(16, h));
  RgbImage out(photo.width + w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < photo.width; ++x) std::copy_n(left.at(x, y), 3, out.at(x, y));
    for (int x = 0; x < w; ++x) std::copy_n(face.image.at(x, y), 3, out.at(photo.width + x, y));
  }
  return out;
}

// Image files of a folder, sorted by name (frame order when ffmpeg numbered them).
std::vector<std::string> image_files(const std::string& dir) {
  // A video given as is: say how to make the folder (ffmpeg), not just what is wrong.
  if (fs::is_regular_file(dir))
    throw InvalidInput(dir + ": a file, not a folder of frames (a video: ffmpeg -i " + dir + " -vf fps=30 DIR/%05d.png)");
  if (!fs::is_directory(dir)) throw InvalidInput(dir + ": not a folder of frames");
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tga"))
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw InvalidInput(dir + ": no image files (png, jpg, bmp, tga) in it");
  return out;
}

void write_fit_csv(const std::string& path, const PhotoFit& f) {
  std::ostringstream s;
  s << std::setprecision(7) << "i,x_detected,y_detected,x_fit,y_fit\n";
  for (int i = 0; i < 68; ++i)
    s << i << ',' << f.detected(i, 0) << ',' << f.detected(i, 1) << ',' << f.fitted(i, 0) << ',' << f.fitted(i, 1) << '\n';
  write_file_atomic(path, s.str());
}

// The portrait of the default face with the fitted weights: the starting portrait (head pose
// and identity removed, which is what the solver and the studio expect).
Eigen::RowVectorXd portrait_of(const FaceKit& kit, const Layout& portrait, const Eigen::VectorXd& w) {
  const Eigen::MatrixXd P = kit.pose_vertices(w.transpose(), portrait.vertices());
  Eigen::RowVectorXd row(2 * portrait.size());
  for (int i = 0; i < portrait.size(); ++i) row.segment<2>(2 * i) = P.block<1, 2>(0, 3 * i);
  return row;
}

void cmd_photo(CLI::App& app) {
  auto* c = app.add_subcommand(
      "photo",
      "Pose from a photo: dlib finds the 68 landmarks of the largest face; the face kit's head pose\n"
      "(weak perspective: rotation, scale, 2D shift), identity and the kit's 53 expression weights are\n"
      "fitted to them jointly (the jaw points slide along the face outline); writes them as the 52 ARKit\n"
      "weights (--out-weights, Live Link Face CSV), the starting portrait, the fitted points and OBJs.\n"
      "--frames fits a folder of frames into one take, smoothed in time (a video: ffmpeg -i in.mp4\n"
      "-vf fps=30 DIR/%05d.png; --fps if not 30). Pixel coordinates (--out-fit, --out-overlay) are in the image\n"
      "as a viewer shows it: a JPEG's or PNG's EXIF Orientation tag (a phone's sideways photo) is applied first.\n"
      "No sure face found (none, or dlib's score under 0.5): the image is also tried turned 90°, 270° and 180°\n"
      "(the points stay in its own pixels). docs/PHOTO.md");
  auto data = std::make_shared<std::string>(default_data_dir());
  auto image = std::make_shared<std::string>(), db_path = std::make_shared<std::string>();
  auto frames = std::make_shared<std::string>(), neutral = std::make_shared<std::string>();
  auto out_w = std::make_shared<std::string>(), out_p = std::make_shared<std::string>();
  auto out_fit = std::make_shared<std::string>(), out_obj = std::make_shared<std::string>();
  auto out_overlay = std::make_shared<std::string>(), model = std::make_shared<std::string>();
  auto smooth = std::make_shared<double>(20.0), fps = std::make_shared<double>(30.0);
  input(c->add_option("IMAGE", *image, "the photo (PNG, JPEG, BMP, TGA)"));
  // Required, but checked in the callback after IMAGE / --frames, so that a bare 'mien photo' says
  // what is missing first (CLI11 checks ->required() before any callback). The help says REQUIRED
  // through option_text, CLI11's help-only text: its type name is also in CLI11's own errors ("--db:
  // 1 required TEXT missing", not "TEXT REQUIRED missing").
  input(c->add_option("--db", *db_path, "database file (mien build-db): its portrait layout")->option_text("TEXT REQUIRED"));
  input_folder(c->add_option("--frames", *frames, "a folder of frames (sorted by name) instead of IMAGE; without --neutral the lids are read against the take's own (squints, wide eyes)"),
               {"*.png", "*.jpg", "*.jpeg", "*.bmp", "*.tga"});  // what image_files reads
  input(c->add_option("--neutral", *neutral, "a neutral photo of the same person: their face shape and rest landmarks, held for IMAGE (and --frames)"));
  output(c->add_option("--out-weights", *out_w, "Live Link Face CSV of the 52 ARKit weights (one row, or one a frame)"));
  output(c->add_option("--out-portrait", *out_p, "the starting portrait CSV (default face, fitted expression)"));
  output(c->add_option("--out-fit", *out_fit, "CSV i,x_detected,y_detected,x_fit,y_fit in the image's pixels"));
  output_folder(c->add_option("--out-obj", *out_obj, "folder for person.obj (fitted face shape + expression) and default.obj"), {"*.obj", "*.mtl"});
  output(c->add_option("--out-overlay", *out_overlay, "PNG: the photo with detected (green) and fitted (red) points, beside the expression"));
  c->add_option("--smooth", *smooth, "--frames: weight of the pull toward the previous frame")->capture_default_str();
  // The take's timecodes: the rate the frames were cut at (ffmpeg's -vf fps=N), else a clip cut at
  // 60 (Live Link Face's own rate) would play at half speed.
  auto* fps_opt = c->add_option("--fps", *fps, "--frames: the frames' rate (ffmpeg's -vf fps=N), for the take's timecodes")
                      ->check(CLI::PositiveNumber)
                      ->capture_default_str();
  input(c->add_option("--model", *model, "shape_predictor_68_face_landmarks.dat (default: found, see docs/PHOTO.md)"));
  data_folder(c->add_option("--data", *data, "data folder")->capture_default_str());
  c->footer(
      "Examples:\n"
      "  mien photo face.jpg --db mien.db --out-weights w.csv --out-fit fit.csv --out-overlay overlay.png\n"
      "  mien photo smile.jpg --neutral rest.jpg --db mien.db --out-weights w.csv --out-obj faces\n"
      "  mien photo --frames frames --fps 30 --db mien.db --out-weights take.csv   (after ffmpeg -i clip.mp4 -vf fps=30 "
      "frames/%05d.png)");
  implicit_paths(c, [=](std::vector<NamedPath>& in, std::vector<NamedPath>&) {
    in.push_back({"(landmark layout)", landmark_layout_path()});
  });
  c->callback([=] {
    if (image->empty() == frames->empty()) throw InvalidInput("photo: give one IMAGE or --frames DIR");
    if (db_path->empty()) throw InvalidInput("photo: --db is required (see 'mien photo --help')");
    if (frames->empty() && fps_opt->count()) throw InvalidInput("photo --fps is for --frames");
    if (!frames->empty() && (!out_p->empty() || !out_fit->empty() || !out_obj->empty() || !out_overlay->empty()))
      throw InvalidInput("photo --frames writes --out-weights only");
    if (!frames->empty() && out_w->empty()) throw InvalidInput("photo --frames needs --out-weights");
    // Read every input before any output is written.
    const std::vector<std::string> files = frames->empty() ? std::vector<std::string>{*image} : image_files(*frames);
    const Database db = open_database(*db_path);
    const FaceKit kit = load_kit(*data);
    const PhotoFitter fitter(kit, read_landmark_layout(landmark_layout_path(), kit.num_vertices()));
    auto t0 = std::chrono::steady_clock::now();
    const LandmarkDetector detector(*model);
    std::cerr << "landmark model loaded in " << std::lround(ms_since(t0)) << " ms\n";

    PhotoFitOptions opt;
    if (!neutral->empty()) {
      const RgbImage neutral_image = read_image(*neutral);
      const auto f = detector.detect(neutral_image);
      if (!f) throw InvalidInput(*neutral + ": no face found");
      opt = with_neutral_photo(opt, fitter, neutral_image, f->points);
    }
    if (!frames->empty()) {
      std::vector<Eigen::MatrixXd> pts(files.size());
      std::vector<PhotoFitOptions> measured(files.size());
      int found = 0;
      for (size_t i = 0; i < files.size(); ++i) {
        progress("frames", static_cast<long>(i + 1), static_cast<long>(files.size()));
        const RgbImage im = read_image(files[i]);
        const auto f = detector.detect(im);
        if (f) {
          // dlib's mouth moved with its box (FaceLandmarks::smaller_box_points): the reading the
          // face fits better as a still, as the still's route chooses it.
          pts[i] = f->smaller_box_points.rows() > 0 ? fit_readings(fitter, im, f->points, f->smaller_box_points, opt).detected
                                                    : Eigen::MatrixXd(f->points);
          measured[i] = with_image_measures({}, im, pts[i]);
          ++found;
        }
      }
      std::cerr << "\n";
      if (found == 0) throw InvalidInput(*frames + ": no face found in any frame");
      opt.temporal = *smooth;
      // The lids' rest: the neutral photo's, else the take's own, chosen here once (fit_sequence's
      // rule) so that what is reported is what the fit uses.
      const bool neutral_rest = opt.eye_lids_rest.size() == 4;
      if (!neutral_rest) {
        std::vector<PhotoFitOptions> with_face;
        for (size_t i = 0; i < files.size(); ++i)
          if (pts[i].size()) with_face.push_back(measured[i]);
        opt.eye_lids_rest = take_eye_lids_rest(with_face);
        opt.take_rest = false;  // taken above
      }
      const std::vector<PhotoFit> fits = fit_sequence(fitter, pts, opt, measured);
      Eigen::MatrixXd W(fits.size(), kit.num_expressions());
      for (size_t i = 0; i < fits.size(); ++i) W.row(i) = fits[i].weights.transpose();
      write_livelink(*out_w, arkit_from_ict(W, kit.expression_names()), *fps);
      std::cout << "frames: " << files.size() << ", with a face: " << found << " (others hold the previous pose)\n"
                << "eyes at rest: "
                << (neutral_rest ? "the neutral photo's"
                    : opt.eye_lids_rest.size() == 4
                        ? "the take's own (the median of its open-eyed frames): squints and wide eyes read against it"
                        : "fewer than " + std::to_string(kTakeRestFrames) +
                              " open-eyed frames: squints of both eyes and wide eyes not read")
                << "\n"
                << "wrote " << *out_w << "\n";
      return;
    }

    const ImageFile file = read_image_file(*image);
    const RgbImage& im = file.image;
    t0 = std::chrono::steady_clock::now();
    const auto f = detector.detect(im);
    const double detect_ms = ms_since(t0);
    if (!f) throw InvalidInput(*image + ": no face found");
    t0 = std::chrono::steady_clock::now();
    const PhotoFit fit = fit_readings(fitter, im, f->points, f->smaller_box_points, opt, &opt);
    const double fit_ms = ms_since(t0);
    const DetectTimings& dt = detector.last_timings();
    const Eigen::Vector3d a = fit.angles_deg();
    static const char* kShown[9] = {"", "", "mirrored", "turned 180°", "flipped upside down", "mirrored and turned 90° anticlockwise",
                                    "turned 90° clockwise", "mirrored and turned 90° clockwise", "turned 90° anticlockwise"};
    std::cout << std::fixed << std::setprecision(1) << *image << ": " << im.width << "×" << im.height
              << (file.orientation != 1 ? std::string(" as shown (EXIF orientation ") + std::to_string(file.orientation) + ": " +
                                              kShown[file.orientation] + " from the pixels as stored)"
                                        : std::string())
              << ", " << f->faces_found << " face(s)"
              << (f->turn ? std::string(" found with the image turned ") + std::to_string(90 * f->turn) + "° clockwise" : std::string())
              << ", the largest " << std::lround(f->box.sizes().x()) << " px wide\n"
              << "head: yaw " << a[0] << "°, pitch " << a[1] << "°, roll " << a[2] << "°, scale "
              << std::setprecision(2) << fit.camera.scale << " px/cm\n"
              << "reprojection error: " << std::setprecision(4) << fit.reprojection << " of the outer-eye-corner distance\n"
              << std::setprecision(1) << "time: detect " << detect_ms << " ms (grey " << dt.convert_ms << ", HOG "
              << dt.detect_ms << ", landmarks " << dt.landmarks_ms << "), fit " << fit_ms << " ms\n"
              << std::setprecision(2) << "eyes (open 0 .. shut 1): right " << opt.eye_closure[0] << ", left "
              << opt.eye_closure[1] << "\n"
              << std::setprecision(1) << "lips (in a beard: measured down the centre line): "
              << (opt.mouth_height > 0 ? std::to_string(std::lround(opt.mouth_height)) + " px tall, dlib's " : "no beard, dlib's ")
              << std::lround((fit.detected.row(57) - fit.detected.row(51)).norm()) << " px\n";
    if (f->smaller_box_points.rows() > 0)  // FaceLandmarks::smaller_box_points
      std::cout << "dlib's mouth moved with its box: read again in a box 10% smaller, "
                << (fit.detected.isApprox(f->points) ? "dlib's box" : "the smaller box") << " kept (the better fit)\n";
    std::vector<std::pair<double, std::string>> top;
    for (int e = 0; e < kit.num_expressions(); ++e)
      if (fit.weights[e] >= 0.05) top.emplace_back(fit.weights[e], kit.expression_names()[e]);
    std::sort(top.rbegin(), top.rend());
    std::cout << "expression:";
    for (const auto& [v, n] : top) std::cout << " " << n << " " << std::setprecision(2) << v;
    std::cout << (top.empty() ? " neutral\n" : "\n");

    if (!out_w->empty()) write_livelink(*out_w, arkit_from_ict(fit.weights.transpose(), kit.expression_names()));
    if (!out_p->empty()) write_portraits(*out_p, portrait_of(kit, db.portrait_layout, fit.weights));
    if (!out_fit->empty()) write_fit_csv(*out_fit, fit);
    if (!out_obj->empty()) {
      create_folder(*out_obj);
      const std::string mtl = facekit_dir(*data) + "/" + kit.neutral().mtllib;
      if (!kit.neutral().mtllib.empty() && fs::exists(mtl))
        fs::copy_file(mtl, *out_obj + "/" + kit.neutral().mtllib, fs::copy_options::overwrite_existing);
      write_obj(*out_obj + "/person.obj", kit.neutral(), kit.pose(kit.identity_shape(fit.identity), fit.weights));
      write_obj(*out_obj + "/default.obj", kit.neutral(), kit.pose(kit.neutral().V, fit.weights));
    }
    if (!out_overlay->empty()) {
      const Eigen::MatrixXd albedo = kit_albedo(kit, db.portrait_layout, true);  // a picture: clean edges
      write_png(*out_overlay, overlay(im, fit, kit, albedo, kit_render_triangles(kit)));
    }
  });
}

void cmd_photo_layout(CLI::App& app) {
  auto* c = app.add_subcommand(
      "photo-layout",
      "Rewrite a landmark layout's (--out, e.g. layouts/landmarks68.csv) vertices for the brows, "
      "nose, eyes, mouth and chin to where\n"
      "dlib finds those landmarks on renders of the kit (the mean face and a few identities): "
      "ICT's\n"
      "own landmark vertices sit a little off dlib's notion of them, which reads as expression");
  auto data = std::make_shared<std::string>(default_data_dir());
  auto out = std::make_shared<std::string>();
  auto renders = std::make_shared<int>(6);
  output(c->add_option("--out", *out,
                       "layout to rewrite (read first; required, no default: the shipped one is "
                       "layouts/landmarks68.csv of the source tree)")
             ->required());
  c->add_option("--renders", *renders, "identities rendered (the first is the mean face)")
      ->capture_default_str();
  auto mirror = std::make_shared<bool>(false);
  auto average = std::make_shared<std::vector<std::string>>();
  c->add_flag("--mirror", *mirror,
              "vote on each render's mirror image too, and choose each left / right pair together, "
              "on vertices\n"
              "the kit's neutral mirrors onto each other (a midline landmark on a midline vertex)");
  c->add_option("--average", *average,
                "parts left out of the vote (chin, brows, nose, eyes, mouth): each left / right "
                "pair moves to the\n"
                "mirrored vertices nearest the average of its two vertices, one of them mirrored")
      ->check(CLI::IsMember({"chin", "brows", "nose", "eyes", "mouth"}));
  auto eyes_from = std::make_shared<std::string>();
  c->add_option("--eyes-from", *eyes_from,
                "eyes left out of the vote: this eye (the subject's right or left) kept, the other on its mirrored\n"
                "vertices (docs/PHOTO.md, session 9, third round: averaging or re-voting the lids adds squints on real rest frames)")
      ->check(CLI::IsMember({"right", "left"}));
  data_folder(c->add_option("--data", *data, "data folder")->capture_default_str());
  c->callback([=] {
    const FaceKit kit = load_kit(*data);
    const std::string text = read_file(*out);
    LandmarkLayout L = read_landmark_layout(*out, kit.num_vertices());
    const Layout portrait = portrait_layout();
    const Eigen::MatrixXd albedo = kit_albedo(kit, portrait);
    const Eigen::MatrixXi tris = kit_render_triangles(kit);
    const Eigen::MatrixXd& V0 = kit.neutral().V;
    const std::vector<int> vm = mirror_vertices(V0, kit.face_region_size());
    const auto paired = [&](int v) {
      return vm[static_cast<size_t>(vm[static_cast<size_t>(v)])] == v;
    };
    // The mirror of landmark i's vertex: vm covers the face region only, the layout may name any
    // vertex of the kit.
    const auto mirrored = [&](int i) {
      const int v = L.vertex[static_cast<size_t>(i)];
      if (v < 0 || v >= kit.face_region_size())
        throw InvalidInput(*out + ": landmark " + std::to_string(i) + "'s vertex " +
                           std::to_string(v) + " is outside the kit's face region (" +
                           std::to_string(kit.face_region_size()) +
                           " vertices), which has no mirror map");
      return vm[static_cast<size_t>(v)];
    };
    const std::vector<int> before = L.vertex;
    // Landmarks the vote leaves alone (--eyes-from, --average): placed here, before the renders,
    // so a bad layout fails at once.
    std::vector<char> fixed(68, 0);
    if (!eyes_from->empty())
      for (int i = 36; i < 48; ++i) {
        fixed[static_cast<size_t>(i)] = 1;
        if ((i < 42) != (*eyes_from == "right")) continue;  // the eye kept
        const int k = L.mirror[static_cast<size_t>(i)];
        L.vertex[static_cast<size_t>(k)] = mirrored(i);
      }
    const auto part = [](int i) {
      return i < 17 ? "chin" : i < 27 ? "brows" : i < 36 ? "nose" : i < 48 ? "eyes" : "mouth";
    };
    for (int i = 0; i < 68; ++i) {
      const int j = L.mirror[static_cast<size_t>(i)];
      if ((i < 17 && i != 8) ||
          std::find(average->begin(), average->end(), part(i)) == average->end())
        continue;
      fixed[static_cast<size_t>(i)] = 1;
      if (j < i) continue;
      Eigen::RowVector3d m = V0.row(L.vertex[static_cast<size_t>(j)]);
      m.x() = -m.x();
      const Eigen::RowVector3d target = 0.5 * (V0.row(L.vertex[static_cast<size_t>(i)]) + m);
      // Candidates: the two vertices and their neighbours (not the vertex nearest in space,
      // which at a closed lid or lip may be on the other one).
      const int a = L.vertex[static_cast<size_t>(i)], b = mirrored(j);
      std::vector<int> cand = {a, b};
      for (int t = 0; t < tris.rows(); ++t)
        for (int k = 0; k < 3; ++k)
          if (tris(t, k) == a || tris(t, k) == b)
            for (int q = 0; q < 3; ++q) cand.push_back(tris(t, q));
      int best = -1;
      double bd = 1e300;
      for (int v : cand)
        if (const double d = (V0.row(v) - target).squaredNorm();
            v < kit.face_region_size() && paired(v) &&
            (i != j || vm[static_cast<size_t>(v)] == v) && d < bd)
          bd = d, best = v;
      if (best < 0)
        throw SolverError("photo-layout: no mirrored vertex pair near landmark " +
                          std::to_string(i));
      L.vertex[static_cast<size_t>(i)] = best;
      L.vertex[static_cast<size_t>(j)] = vm[static_cast<size_t>(best)];
    }
    const LandmarkDetector detector;
    std::vector<std::map<int, int>> votes(68);
    for (int r = 0; r < *renders; ++r) {
      const Eigen::VectorXd c = r == 0 ? Eigen::VectorXd::Zero(kit.num_identities())
                                       : random_identity(kit.num_identities(), 100 + r);
      const Eigen::MatrixXd V = kit.identity_shape(c);
      const FaceRender fr = render_face(V, tris, albedo, 640, 640);
      const Eigen::MatrixXd P = fr.camera.project(V);
      for (int flip = 0; flip <= (*mirror ? 1 : 0); ++flip) {
        // On the mirror image dlib's landmark i is the subject's other side: landmark mirror[i]
        // of the render, at the column mirrored back.
        RgbImage im = fr.image;
        if (flip)
          for (int y = 0; y < im.height; ++y)
            for (int x = 0; x < im.width; ++x)
              std::copy_n(fr.image.at(im.width - 1 - x, y), 3, im.at(x, y));
        const auto f = detector.detect(im, 640.0 * 480.0, false);  // a render is upright
        if (!f)
          throw SolverError("photo-layout: dlib found no face on render " + std::to_string(r) +
                            (flip ? " mirrored" : ""));
        for (int i = 8; i < 68; ++i) {
          if (i > 8 && i < 17) continue;
          const int li = flip ? L.mirror[static_cast<size_t>(i)] : i;
          Eigen::RowVector2d p = f->points.row(i);
          if (flip) p.x() = im.width - 1 - p.x();
          const int x = std::clamp(static_cast<int>(std::lround(p.x())), 0, 639);
          const int y = std::clamp(static_cast<int>(std::lround(p.y())), 0, 639);
          const int t = fr.triangle[static_cast<size_t>(y) * 640 + x];
          if (t < 0) continue;
          int best = -1;
          double bd = 1e300;
          for (int k = 0; k < 3; ++k) {
            const int v = tris(t, k);
            const double d = (P.row(v) - p).squaredNorm();
            if (v < kit.face_region_size() && d < bd) bd = d, best = v;
          }
          if (best >= 0) ++votes[static_cast<size_t>(li)][best];
        }
      }
    }
    for (int i = 0; i < 68; ++i)
      if (fixed[static_cast<size_t>(i)]) votes[static_cast<size_t>(i)].clear();
    if (*mirror)
      for (int i = 0; i < 68; ++i) {
        const int j = L.mirror[static_cast<size_t>(i)];
        if (j < i ||
            (votes[static_cast<size_t>(i)].empty() && votes[static_cast<size_t>(j)].empty()))
          continue;
        // Each vertex v for i scores i's votes for it and j's for its mirror; a midline
        // landmark takes only midline vertices (its own mirror).
        std::map<int, int> score;
        for (const auto& [v, n] : votes[static_cast<size_t>(i)]) score[v] += n;
        for (const auto& [u, n] : votes[static_cast<size_t>(j)])
          score[vm[static_cast<size_t>(u)]] += n;
        int best = -1, bn = 0;
        for (const auto& [v, n] : score)
          if (paired(v) && (i != j || vm[static_cast<size_t>(v)] == v) && n > bn) bn = n, best = v;
        if (best < 0)
          throw SolverError("photo-layout: no mirrored vertex pair for landmark " +
                            std::to_string(i));
        L.vertex[static_cast<size_t>(i)] = best;
        L.vertex[static_cast<size_t>(j)] = vm[static_cast<size_t>(best)];
        votes[static_cast<size_t>(i)].clear();
        votes[static_cast<size_t>(j)].clear();
      }
    for (int i = 0; i < 68; ++i) {
      if (votes[i].empty()) continue;
      const auto top =
          std::max_element(votes[i].begin(), votes[i].end(),
                           [](const auto& a, const auto& b) { return a.second < b.second; });
      L.vertex[i] = top->first;
    }
    int moved = 0;
    for (int i = 0; i < 68; ++i)
      moved += L.vertex[static_cast<size_t>(i)] != before[static_cast<size_t>(i)];
    // Rewrite the vertex column only, keeping every comment and the other columns.
    std::istringstream in(text);
    std::ostringstream o;
    std::string line;
    bool header = false;
    while (std::getline(in, line)) {
      if (line.rfind("# snapped:", 0) == 0) continue;
      if (!line.empty() && line[0] != '#' && !header) {
        header = true;
        o << "# snapped: vertices of 8 and 17..67 moved to where dlib finds them on " << *renders
          << " renders of the kit"
          << (*mirror ? " and their mirror images, each left / right pair on mirrored vertices"
                      : "")
          << (eyes_from->empty() ? "" : "; the eyes not voted: the " + *eyes_from + " eye kept, the other its mirror")
          << (average->empty() ? "" : "; not voted, each pair mirror-averaged:");
        for (const auto& a : *average) o << " " << a;
        o << " (mien photo-layout --renders " << *renders << (*mirror ? " --mirror" : "");
        for (const auto& a : *average) o << " --average " << a;
        if (!eyes_from->empty()) o << " --eyes-from " << *eyes_from;
        o << ")\n";
        o << line << "\n";
        continue;
      }
      if (line.empty() || line[0] == '#') {
        o << line << "\n";
        continue;
      }
      std::vector<std::string> f;
      std::stringstream ls(line);
      std::string cell;
      while (std::getline(ls, cell, ',')) f.push_back(cell);
      if (line.back() == ',') f.push_back("");
      const int i = std::stoi(f[0]);
      f[2] = std::to_string(L.vertex[i]);
      for (size_t k = 0; k < f.size(); ++k) o << (k ? "," : "") << f[k];
      o << "\n";
    }
    write_file_atomic(*out, o.str());
    const std::vector<int> odd = mirror_inconsistent_landmarks(L, vm);
    std::cout << "moved " << moved << " of 68 landmark vertices; " << odd.size()
              << " landmarks off their mirror's mirrored vertex:";
    for (int i : odd) std::cout << " " << i;
    std::cout << "\nwrote " << *out << "\n";
  });
}

}  // namespace

void register_photo(CLI::App& app) {
  cmd_photo(app);
  cmd_photo_layout(app);
}

}  // namespace mien::cli
