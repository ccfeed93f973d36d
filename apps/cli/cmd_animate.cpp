// mien animate: keys (weights or portraits) or a take → glTF with ARKit morph targets and
// their animation, or a Live Link Face CSV, at a chosen frame rate.
#include <chrono>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "mien/anim/anim.h"
#include "mien/anim/export.h"
#include "mien/anim/keys_json.h"
#include "mien/character/rig.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/refine/refine.h"

namespace mien::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const char* kAnimateHelp = R"(Write an animation (or one pose) as glTF 2.0 binary or Live Link Face CSV.

Input, one of:
  --keys KEYS.json   keys on a timeline:
                       {"keys": [{"time": 0.0, "weights": {"jawOpen": 0.5, "eyeBlinkLeft": 1}},
                                 {"time": 1.0, "portrait": [x0, y0, x1, y1, ...], "interp": "linear"},
                                 {"time": 2.0, "weights": {}}]}
                     time: seconds, >= 0, strictly increasing. weights: ARKit names (camelCase
                     "jawOpen" or Live Link's "JawOpen"), each in [0,1]; names not given are 0.
                     portrait: the 142 numbers of a portrait (cm, as mien portrait writes);
                     it is solved to weights with the refine solver (needs --db).
                     interp (optional): how the weights go to the next key: cubic (default;
                     monotone, never outside [0,1]), linear or step.
  --weights TAKE.csv a Live Link Face take (its timecodes give the times).

Output (--out, by extension):
  .glb  the face with 52 ARKit morph targets (mesh.extras.targetNames) and an animation of
        their weights sampled at --fps (LINEAR between frames); one key: the weights set, no
        animation. --faces N writes N faces (the default face + random identities):
        OUT for the first, OUT_face1.glb ... for the others. --face RIG.glb animates that
        file's mesh instead (its targets matched by ARKit name); a rig
        of mien's is placed where the file it was made from had the head (in metres).
  .csv  Live Link Face CSV at --fps (the 63 columns of a real take).
Bad input (unknown names, times out of order, NaN, weights outside [0,1], no keys) stops
with one line naming the key; nothing is written.)";

// A take as keys: one linear key per valid frame at its timecode (from the first frame).
std::vector<Key> keys_of_take(const std::string& path) {
  const Take take = read_take(path);
  std::vector<Key> keys;
  const double t0 = livelink_seconds(take.timecodes[0]);
  for (Eigen::Index r = 0; r < take.weights.rows(); ++r) {
    Key k;
    k.time = livelink_seconds(take.timecodes[r]) - t0;
    k.weights = take.weights.row(r).transpose();
    k.interp = Interp::Linear;
    if (!keys.empty() && !(k.time > keys.back().time))
      throw InvalidInput(path + ": row " + std::to_string(r + 2) + ": timecode " + take.timecodes[r] +
                         " is not after the previous one");
    keys.push_back(std::move(k));
  }
  return keys;
}

std::string face_path(const std::string& out, size_t i) {
  if (i == 0) return out;
  const fs::path p(out);
  return (p.parent_path() / (p.stem().string() + "_face" + std::to_string(i) + p.extension().string())).string();
}

}  // namespace

void register_animate(CLI::App& app) {
  auto* c = app.add_subcommand("animate", "Keys or a take → glTF (ARKit morph targets + animation) or Live Link CSV");
  c->footer(kAnimateHelp);
  auto data = std::make_shared<std::string>(default_data_dir());
  auto keys_path = std::make_shared<std::string>(), take_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>(), face = std::make_shared<std::string>(), db_path = std::make_shared<std::string>();
  auto fps = std::make_shared<double>(30.0);
  auto faces = std::make_shared<int>(1);
  auto seed = std::make_shared<unsigned>(1);
  data_folder(c->add_option("--data", *data, "data folder (face kit, takes)")->capture_default_str());
  auto* ko = input(c->add_option("--keys", *keys_path, "KEYS.json (format below)"));
  auto* wo = input(c->add_option("--weights", *take_path, "a Live Link Face take (CSV, plain or .gz)"));
  ko->excludes(wo);
  output(c->add_option("--out", *out, "OUT.glb or OUT.csv")->required());
  c->add_option("--fps", *fps, "frames per second of the output")->capture_default_str()->check(real_range(1, 240));
  auto* fo = input(c->add_option("--face", *face, "a .glb with ARKit-named morph targets to animate (e.g. mien rig's output)"));
  // --face writes that one character: a --faces / --seed beside it would be silently ignored.
  fo->excludes(c->add_option("--faces", *faces, "faces to write: the default face plus N-1 random identities")
                   ->capture_default_str()->check(CLI::Range(1, 64)));
  fo->excludes(c->add_option("--seed", *seed, "seed of the random identities")->capture_default_str());
  input(c->add_option("--db", *db_path, "database (mien build-db), to solve keys given as portraits"));
  implicit_paths(c, [=](std::vector<NamedPath>&, std::vector<NamedPath>& outs) {
    for (int i = 1; i < *faces; ++i) outs.push_back({"--out (face " + std::to_string(i) + ")", face_path(*out, i)});
  });
  c->callback([=] {
    const auto t_start = std::chrono::steady_clock::now();
    if (keys_path->empty() == take_path->empty()) throw InvalidInput("animate: give --keys KEYS.json or --weights TAKE.csv");
    const bool to_csv = has_extension(*out, ".csv");
    if (!to_csv && !has_extension(*out, ".glb")) throw InvalidInput(*out + ": --out must end in .glb or .csv");
    if (to_csv && (!face->empty() || *faces > 1))
      throw InvalidInput(*out + ": a Live Link CSV holds weights only (--face/--faces are for .glb)");
    // A head mesh of the user's own (OBJ, FBX…) is rigged first: said before any work, with how.
    if (!face->empty() && !has_extension(*face, ".glb"))
      throw InvalidInput(*face + ": --face takes a .glb with ARKit morph targets; rig a mesh first: mien rig --mesh " +
                         *face + " --out " + (fs::path(*face).parent_path() / fs::path(*face).stem()).string() +
                         ".rig.glb");

    std::unique_ptr<FaceKit> kit;
    auto need_kit = [&]() -> const FaceKit& {
      if (!kit) kit = std::make_unique<FaceKit>(load_kit(*data));
      return *kit;
    };
    std::vector<Key> keys;
    if (!keys_path->empty()) {
      auto raw = read_keys_json(*keys_path);
      const bool any_portrait = std::any_of(raw.begin(), raw.end(), [](const RawKey& k) { return k.has_portrait; });
      if (any_portrait) {
        if (db_path->empty()) throw InvalidInput(*keys_path + ": a key has a portrait: give --db to solve it");
        const Database db = open_database(*db_path);
        const PortraitSolver solver(db, need_kit(), SolverKind::Refine);
        for (size_t i = 0; i < raw.size(); ++i) {
          if (!raw[i].has_portrait) continue;
          Key& k = raw[i].key;
          if (k.portrait.size() != db.frames.portraits.cols())
            throw InvalidInput(*keys_path + ": key " + std::to_string(i) + ": portrait has " +
                               std::to_string(k.portrait.size()) + " numbers, the database's have " +
                               std::to_string(db.frames.portraits.cols()));
          const Match m = solver.solve(k.portrait);
          k.weights = arkit_from_ict(m.expression, db.weight_names).row(0).transpose();
          if (m.far) std::fprintf(stderr, "animate: key %zu's portrait is far from anything in the database\n", i);
        }
      }
      for (auto& r : raw) keys.push_back(std::move(r.key));
    } else {
      keys = keys_of_take(*take_path);
    }
    check_keys(keys, 0.0, 1.0);
    const Eigen::VectorXd times = keys.size() == 1 ? Eigen::VectorXd::Zero(1) : sample_times(keys, *fps);
    const Eigen::MatrixXd W = keys.size() == 1 ? Eigen::MatrixXd(keys[0].weights.transpose()) : sample(keys, *fps);

    if (to_csv) {
      write_livelink(*out, W, *fps);
      std::printf("wrote %s: %ld frame%s at %g fps (%.2f s)\n", out->c_str(), (long)W.rows(), W.rows() > 1 ? "s" : "", *fps,
                  times(times.size() - 1) - times(0));
      return;
    }
    std::vector<GltfMesh> meshes;
    if (!face->empty()) {
      meshes.push_back(read_gltf(*face));
      // A rig of mien's: where the user's file had the head. Any other .glb stays in its mesh's own
      // frame, as before: parse_gltf keeps only node 0's rotation and translation (not its scale
      // nor its parents), so passing that on would place the mesh half-way (review19).
      GltfMesh& m = meshes.back();
      if (!place_in_source_frame(m, *face)) m.node_rotation.setIdentity(), m.node_translation.setZero();
    } else {
      const FaceKit& k = need_kit();
      std::vector<Eigen::VectorXd> ids = {Eigen::VectorXd()};
      std::vector<std::string> names = {"face0"};
      for (int i = 1; i < *faces; ++i) {
        ids.push_back(random_identity(k.num_identities(), *seed + i));
        names.push_back("face" + std::to_string(i));
      }
      meshes = kit_faces_gltf(k, ids, names);
    }
    std::vector<std::string> bytes;  // every file is built before any is written
    for (auto& m : meshes) {
      const int matched = set_arkit_weights(m, times, W);
      if (matched == 0)
        throw InvalidInput(*face + ": no morph target has an ARKit name; rig it first: mien rig --mesh " + *face +
                           " --out RIG.glb");
      bytes.push_back(gltf_binary(m, kFaceGltfOptions));
    }
    for (size_t i = 0; i < meshes.size(); ++i) write_file_atomic(face_path(*out, i), bytes[i]);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    // The animation's length, then the time the export took (said apart: "61 frames ... in 3.03 s"
    // read as a 3-second animation of a 2-second one).
    char length[64];
    std::snprintf(length, sizeof length, " (%.2f s)", times(times.size() - 1) - times(0));
    std::printf("wrote %zu face%s (%s%s, %.1f MB%s): %ld frame%s at %g fps%s; took %.2f s\n", meshes.size(),
                meshes.size() > 1 ? "s" : "", out->c_str(), meshes.size() > 1 ? " and _face1…" : "",
                bytes[0].size() / 1e6, meshes.size() > 1 ? " each" : "", (long)W.rows(), W.rows() > 1 ? "s" : "", *fps,
                W.rows() > 1 ? length : " (one pose, no animation)", secs);
  });
}

}  // namespace mien::cli
