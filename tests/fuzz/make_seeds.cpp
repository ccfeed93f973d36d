// Writes the fuzz targets' seed corpora from the default data: a small real database (the
// first frames of one take), the head of a take, portraits of real frames, a patch of the face
// mesh, the layouts and a real session. Usage: fuzz_seeds DATA LAYOUTS OUT.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "mien/database/database.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/portrait_csv.h"

namespace fs = std::filesystem;
using namespace mien;

namespace {
void put(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: fuzz_seeds DATA LAYOUTS OUT\n";
    return 2;
  }
  const std::string data = argv[1], layouts = argv[2];
  const fs::path out = argv[3];
  try {
    const FaceKit kit = FaceKit::load(data + "/ICT-FaceKit/FaceXModel", 4);
    const Layout m = read_layout(layouts + "/markers.csv"), p = read_layout(layouts + "/portrait.csv");
    const std::string take_path = data + "/LiveLinkFace-takes/apfel.csv.gz";
    const std::string take_text = read_file(take_path);

    // Live Link: the header and the first 12 rows (drop-outs included when there are some).
    size_t cut = 0;
    for (int lines = 0; lines < 13 && cut != std::string::npos; ++lines) cut = take_text.find('\n', cut + 1);
    put(out / "livelink/apfel_head.csv", take_text.substr(0, cut == std::string::npos ? take_text.size() : cut + 1));

    // A database of the take's first 40 frames: the payload after the 24-byte header (the
    // harness writes the header and checksum itself).
    Take take = parse_livelink(take_text, take_path);
    const int n = std::min<int>(40, static_cast<int>(take.weights.rows()));
    take.weights = take.weights.topRows(n).eval();
    take.timecodes.resize(n);
    const Database db = build_database(kit, m, p, frames_from_take(kit, m, p, take), {6});
    const fs::path tmp = out / "tmp.db";
    save_database(tmp.string(), db);
    put(out / "database/apfel40.bin", read_file(tmp.string()).substr(24));
    fs::remove(tmp);

    // Portraits of 5 real frames.
    const fs::path pc = out / "portrait_csv/apfel5.csv";
    fs::create_directories(pc.parent_path());
    write_portraits(pc.string(), db.frames.portraits.topRows(5));

    // The face mesh's first 400 vertices and the faces among them, with UVs when they fit.
    const Mesh& mesh = kit.neutral();
    std::string obj = "mtllib m.mtl\n";
    const int nv = 400;
    for (int i = 0; i < nv; ++i)
      obj += "v " + std::to_string(mesh.V(i, 0)) + " " + std::to_string(mesh.V(i, 1)) + " " + std::to_string(mesh.V(i, 2)) + "\n";
    for (int i = 0; i < std::min<int>(nv, static_cast<int>(mesh.UV.rows())); ++i)
      obj += "vt " + std::to_string(mesh.UV(i, 0)) + " " + std::to_string(mesh.UV(i, 1)) + "\n";
    obj += "usemtl skin\n";
    for (int f = 0; f < mesh.num_faces(); ++f) {
      bool in = true;
      for (int c = mesh.face_start[f]; c < mesh.face_start[f + 1]; ++c)
        in = in && mesh.corner_v[c] < nv && mesh.corner_uv[c] < nv;
      if (!in) continue;
      obj += "f";
      for (int c = mesh.face_start[f]; c < mesh.face_start[f + 1]; ++c)
        obj += " " + std::to_string(mesh.corner_v[c] + 1) + (mesh.corner_uv[c] >= 0 ? "/" + std::to_string(mesh.corner_uv[c] + 1) : "");
      obj += "\n";
    }
    put(out / "obj/face_patch.obj", obj);

    // The patch as mien's glTF: one morph target (a jaw-ish offset) and a two-key animation.
    GltfMesh g = gltf_mesh_from_obj(parse_obj(obj, "patch.obj"));
    g.target_names = {"jawOpen"};
    g.targets = {Eigen::MatrixXd::Constant(g.V.rows(), 3, 0.1)};
    g.weights = Eigen::VectorXd::Constant(1, 0.5);
    g.animation.times = Eigen::Vector2d(0.0, 1.0);
    g.animation.weights = Eigen::MatrixXd::Identity(2, 1);
    put(out / "gltf/face_patch.glb", gltf_binary(g));
    g.animation.times.resize(0);
    put(out / "gltf/face_patch_dense.glb", gltf_binary(g, {.sparse = false}));

    // The float32 vertex file: 3 poses of 3 vertices (the harness's first byte 11 = 3 vertices).
    std::string f32(1, static_cast<char>(11));
    for (int k = 0; k < 27; ++k) {
      const float v = static_cast<float>(mesh.V(k / 3, k % 3));
      f32.append(reinterpret_cast<const char*>(&v), 4);
    }
    put(out / "vertices_f32/three_poses.bin", f32);

    // A session on the neutral portrait with two faces, as the studio saves it.
    nlohmann::json session = {
        {"format", "mien-studio-session"},
        {"version", 1},
        {"portrait", std::vector<double>(db.neutral_portrait.data(), db.neutral_portrait.data() + db.neutral_portrait.size())},
        {"faces", {{{"name", "default"}, {"identity", nlohmann::json::array()}}, {{"name", "b"}, {"identity", {0.5, -1.0, 0.25}}}}},
        {"toggles", {{"propagation", true}, {"symmetric", false}, {"show_neighbors", false}, {"wireframe", false},
                     {"show_markers", false}, {"outline", true}, {"deformer", "blendshapes"}, {"solver", "refine"}}},
        {"camera", {{"target", {0.0, 1.5, 0.0}}, {"yaw", 0.1}, {"pitch", -0.05}, {"distance", 60.0}}}};
    put(out / "session/two_faces.json", session.dump(1) + "\n");
  } catch (const std::exception& e) {
    std::cerr << "fuzz_seeds: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
