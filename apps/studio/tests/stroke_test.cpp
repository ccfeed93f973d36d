// stroke_strip: the portrait's lines as one triangle strip each. Checked by rasterising its
// triangles in software (alpha interpolated, blended over each other as GL blends them).
#include <gtest/gtest.h>
#include <imgui.h>

#include <cmath>

#include "panels.h"

using namespace mien::studio;

namespace {

// Distance from q to the polyline p (closed: with the last-to-first segment); beyond_end: its
// nearest point is an open line's first or last point, and q lies past it.
float distance_to(const ImVec2& q, const std::vector<ImVec2>& p, bool closed, bool* beyond_end = nullptr) {
  float best = 1e30f;
  if (beyond_end) *beyond_end = false;
  const size_t segs = closed ? p.size() : p.size() - 1;
  for (size_t k = 0; k < segs; ++k) {
    const ImVec2 a = p[k], b = p[(k + 1) % p.size()];
    const float dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
    const float t0 = ((q.x - a.x) * dx + (q.y - a.y) * dy) / len2, t = std::clamp(t0, 0.0f, 1.0f);
    const float d = std::hypot(q.x - a.x - t * dx, q.y - a.y - t * dy);
    if (d < best) {
      best = d;
      if (beyond_end) *beyond_end = !closed && ((k == 0 && t0 < 0) || (k + 1 == segs && t0 > 1));
    }
  }
  return best;
}

// The coverage (0..1) at q of the triangles idx[first..] of dl: each triangle's vertex alpha
// interpolated, blended "over" the others.
float coverage(const ImDrawList& dl, int first_idx, const ImVec2& q) {
  float clear = 1;
  for (int i = first_idx; i + 2 < dl.IdxBuffer.Size; i += 3) {
    const ImDrawVert* v[3];
    for (int k = 0; k < 3; ++k) v[k] = &dl.VtxBuffer[dl.IdxBuffer[i + k]];
    const float d = (v[1]->pos.y - v[2]->pos.y) * (v[0]->pos.x - v[2]->pos.x) +
                    (v[2]->pos.x - v[1]->pos.x) * (v[0]->pos.y - v[2]->pos.y);
    if (std::abs(d) < 1e-12f) continue;
    const float l0 = ((v[1]->pos.y - v[2]->pos.y) * (q.x - v[2]->pos.x) + (v[2]->pos.x - v[1]->pos.x) * (q.y - v[2]->pos.y)) / d;
    const float l1 = ((v[2]->pos.y - v[0]->pos.y) * (q.x - v[2]->pos.x) + (v[0]->pos.x - v[2]->pos.x) * (q.y - v[2]->pos.y)) / d;
    const float l2 = 1 - l0 - l1;
    if (l0 < -1e-5f || l1 < -1e-5f || l2 < -1e-5f) continue;
    auto alpha = [](const ImDrawVert* x) { return ((x->col >> IM_COL32_A_SHIFT) & 0xFF) / 255.0f; };
    clear *= 1 - (l0 * alpha(v[0]) + l1 * alpha(v[1]) + l2 * alpha(v[2]));
  }
  return 1 - clear;
}

}  // namespace

TEST(StrokeStrip, CoversTheLineAtFullColourAndNothingFarFromIt) {
  ImGuiContext* ctx = ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.DisplaySize = ImVec2(400, 300);
  io.IniFilename = nullptr;
  unsigned char* px;
  int tw, th;
  io.Fonts->GetTexDataAsRGBA32(&px, &tw, &th);
  ImGui::NewFrame();
  ImGui::Begin("w");
  ImDrawList* dl = ImGui::GetWindowDrawList();
  // A zigzag with a sharp turn, widths from thin to thick; open, then closed.
  const std::vector<ImVec2> p = {{50, 50}, {90, 60}, {130, 40}, {140, 90}, {100, 120}, {60, 100}};
  const std::vector<float> w = {0.8f, 1.5f, 3.0f, 5.0f, 2.0f, 2.0f};
  for (const bool closed : {false, true}) {
    const int first = dl->IdxBuffer.Size;
    stroke_strip(dl, p, w, closed, IM_COL32(30, 30, 40, 255));
    const int segs = closed ? 6 : 5;
    // 6 triangles a segment, and on the open line a round end where it is wider than 1.6 px (the
    // last point only): ImGui's anti-aliased disc of 10 segments, 28 triangles.
    EXPECT_EQ(dl->IdxBuffer.Size - first, 18 * segs + (closed ? 0 : 84));
    long inside = 0, near = 0;
    for (float y = 30; y <= 130; y += 0.25f)
      for (float x = 40; x <= 150; x += 0.25f) {
        const ImVec2 q(x, y);
        bool beyond_end = false;
        const float d = distance_to(q, p, closed, &beyond_end);
        const float c = coverage(*dl, first, q);
        // The nearest point's width bounds the core (widths vary linearly along a segment, so
        // the smaller of a segment's two ends is a safe lower bound): take the thinnest, 0.8 px.
        if (d <= 0.39f && !beyond_end) {  // (the thin first end is cut square)
          ++inside;
          EXPECT_GT(c, 0.99f) << "full colour on the line at " << x << "," << y << " (d " << d << ")";
        }
        // Beyond the widest half-width plus the fringe, mitred (×2): nothing.
        if (d > 2 * (5.0f / 2 + 1)) EXPECT_EQ(c, 0.0f) << "nothing far from the line at " << x << "," << y;
        near += c > 0;
      }
    EXPECT_GT(inside, 1000);
    EXPECT_GT(near, inside);
  }
  ImGui::End();
  ImGui::EndFrame();
  ImGui::DestroyContext(ctx);
}
