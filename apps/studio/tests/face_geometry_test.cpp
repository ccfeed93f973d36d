// FaceGeometry::front_facing: what the renderer hands to GL when it culls back faces must hold
// every triangle GL's own culling keeps, or pixels would go missing.
#include <gtest/gtest.h>

#include <array>
#include <set>

#include "app_state.h"
#include "face_geometry.h"
#include "studio_fixture.h"

using namespace mien;
using namespace mien::studio;
using mien::studio::testing::Fixture;

TEST(FaceGeometry, FrontFacingHoldsEveryTriangleGlKeeps) {
  const Fixture& fx = Fixture::get();
  const FaceGeometry g = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout);
  std::vector<float> buf;
  Eigen::MatrixXf tn;
  g.update(buf, tn, fx.kit.neutral().V, true);
  for (const auto [yaw, pitch] : {std::pair{0.0f, 0.0f}, {0.9f, 0.2f}, {3.1f, -0.4f}, {-1.6f, 1.2f}}) {
    Camera cam;
    cam.target = Eigen::Vector3f(0, 0, 0);
    for (int v = 0; v < g.num_vertices; ++v) cam.target += Eigen::Vector3f(buf.data() + 6 * v) / float(g.num_vertices);
    cam.yaw = yaw, cam.pitch = pitch, cam.distance = 60;
    const Eigen::Matrix4f M = camera_matrix(cam, 0.8f);
    const Eigen::Vector3f eye = camera_eye(cam);
    std::vector<unsigned> out;
    g.front_facing(buf, tn, eye, out);
    ASSERT_EQ(out.size() % 3, 0u);
    std::set<std::array<unsigned, 3>> kept;
    for (size_t i = 0; i < out.size(); i += 3) kept.insert({out[i], out[i + 1], out[i + 2]});
    // GL's rule, brute force: counter-clockwise in normalised device coordinates is front.
    long gl_front = 0, missing = 0;
    for (Eigen::Index t = 0; t < g.tris.rows(); ++t) {
      Eigen::Vector2f p[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector4f c = M * Eigen::Vector3f(buf.data() + 6 * g.tris(t, k)).homogeneous();
        p[k] = c.head<2>() / c.w();
      }
      const Eigen::Vector2f a = p[1] - p[0], b = p[2] - p[0];
      if (a.x() * b.y() - a.y() * b.x() <= 0) continue;
      ++gl_front;
      const std::array<unsigned, 3> tri{unsigned(g.tris(t, 0)), unsigned(g.tris(t, 1)), unsigned(g.tris(t, 2))};
      missing += !kept.count(tri);
    }
    EXPECT_EQ(missing, 0) << "yaw " << yaw << " pitch " << pitch;
    // And it does leave out the back: far fewer than all, not many more than GL draws.
    EXPECT_LT(kept.size(), 0.8 * g.tris.rows()) << "yaw " << yaw;
    EXPECT_LT(kept.size(), 1.1 * gl_front) << "yaw " << yaw;
  }
}
