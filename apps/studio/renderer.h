#pragma once
// The 3D view: every posed face shaded (OpenGL 3.3 core), side by side in one off-screen
// texture that the faces panel shows. Needs a current GL context.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "app_state.h"
#include "face_geometry.h"

namespace mien::studio {

class Renderer {
 public:
  /// Prepares the kit's geometry (FaceGeometry::of_kit) and the GL objects. A character face
  /// gets its own geometry (FaceGeometry::of_rig) when it first appears.
  /// msaa: samples per pixel (0 or 1: none). cull: skip back faces (off only to measure).
  /// interactive_scale: the 3D view's resolution (fraction of each side, (0, 1]) while the user
  /// drags or the timeline plays; at rest it is always drawn at full resolution.
  /// interactive_lod: the fraction of each head's triangles drawn then (FaceGeometry::lods[0]; a
  /// head small on screen gets a coarser level, FaceGeometry::lod_for; 1: the full mesh); at rest
  /// always the full mesh.
  Renderer(const FaceKit& kit, const Layout& markers, int msaa = 4, bool cull = true, float interactive_scale = 1.0f,
           float interactive_lod = 1.0f);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// The texture the faces are drawn into (constant for the renderer's life); every texel's
  /// alpha is 1, so what lies under it in the window never shows.
  unsigned texture() const { return color_tex_; }

  /// Draws every face of s.poser into the texture, sized to s.faces_rect × fb_scale; uploads the
  /// meshes (normals recomputed where expression moves vertices) when s.pose_version changed.
  /// interactive (a drag, playback, a held mouse): what changed is drawn at the interactive
  /// scale (the texture is then smaller and shown stretched); the first call after it that is
  /// not interactive draws the same content again at full resolution.
  void render(const AppState& s, float fb_scale = 1.0f, bool interactive = false);

  /// Milliseconds of the last render's positions + normals, its buffer upload (both 0 when nothing
  /// changed) and its draw calls (CPU side; llvmpipe rasterises on the flush).
  double last_normals_ms() const { return normals_ms_; }
  double last_upload_ms() const { return upload_ms_; }
  double last_draw_ms() const { return draw_ms_; }
  /// Triangles handed to GL by the last render that drew (every face; after the front-facing
  /// selection when culling).
  long last_triangles() const { return triangles_; }
  /// Whether the last render() redrew the texture (its content or its resolution changed).
  bool last_drew() const { return drew_; }
  /// Whether the texture holds a reduced picture (drawn while interactive: lower resolution,
  /// decimated heads).
  bool reduced() const { return reduced_; }

 private:
  /// A geometry and its GL buffers (colours, triangles, marker points): the kit's one, shared by
  /// every built-in face, or a character's own.
  struct GeometryGL {
    FaceGeometry geo;
    unsigned color_vbo = 0, ebo = 0, marker_ebo = 0;
    std::vector<unsigned> lod_ebos;  ///< one per level of geo.lods
    explicit GeometryGL(FaceGeometry g);
    ~GeometryGL();
    GeometryGL(const GeometryGL&) = delete;
    GeometryGL& operator=(const GeometryGL&) = delete;
  };
  struct Slot {
    unsigned vao = 0, vbo = 0;
    unsigned lod_vao = 0, lod_vbo = 0;  ///< the decimated level's positions and own normals.
    std::shared_ptr<GeometryGL> gl;
    std::vector<float> buf;       ///< #V×6: position, normal.
    std::vector<float> lod_buf;   ///< #V×6: position, the normals of lods[lod_level] at its vertices.
    int lod_level = -1;
    bool full_stale = false, lod_stale = true;  ///< the pose changed since the buffer was written.
    Eigen::MatrixXf tri_normal;   ///< #T×3 unnormalised (area-weighted) triangle normals.
    unsigned front_ebo = 0;       ///< the triangles that may face the eye (FaceGeometry::front_facing).
    std::vector<unsigned> front;
  };
  void resize(int w, int h);
  void rebuild_slots(const AppState& s);
  /// Writes V into the slot's full buffer (level < 0; full: every vertex) or its decimated
  /// level's (FaceGeometry::update_lod), and uploads that buffer.
  void upload(Slot& slot, const Eigen::MatrixXd& V, bool full, int level = -1);

  std::shared_ptr<GeometryGL> kit_;
  /// Characters' geometries by rig (kept while a face holds the rig: a refit is a new rig).
  std::map<std::shared_ptr<const FaceRig>, std::shared_ptr<GeometryGL>> characters_;
  int msaa_ = 4;
  bool cull_ = true;
  float interactive_scale_ = 1.0f, interactive_lod_ = 1.0f;
  bool drew_ = false, reduced_ = false;
  int width_ = 0, height_ = 0;
  unsigned program_ = 0, surface_program_ = 0, bg_program_ = 0, bg_vao_ = 0;
  unsigned fbo_ = 0, color_tex_ = 0, depth_rb_ = 0;            // resolve target (the texture)
  unsigned ms_fbo_ = 0, ms_color_rb_ = 0, ms_depth_rb_ = 0;    // multisampled render target
  std::vector<Slot> slots_;
  std::uint64_t generation_ = ~0ull, version_ = ~0ull;
  std::vector<float> drawn_key_;  ///< camera, toggles, full size and versions of the texture's content.
  double normals_ms_ = 0, upload_ms_ = 0, draw_ms_ = 0;
  long triangles_ = 0;
};

}  // namespace mien::studio
