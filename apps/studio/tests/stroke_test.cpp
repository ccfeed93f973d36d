// stroke_strip: the portrait's lines as one triangle strip each. Checked by rasterising its
// triangles in software (alpha interpolated, blended over each other as GL blends them).
#include <gtest/gtest.h>
#include <imgui.h>

#include <algorithm>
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
        if (d > 2 * (5.0f / 2 + 1)) {
          EXPECT_EQ(c, 0.0f) << "nothing far from the line at " << x << "," << y;
        }
        near += c > 0;
      }
    EXPECT_GT(inside, 1000);
    EXPECT_GT(near, inside);
  }
  ImGui::End();
  ImGui::EndFrame();
  ImGui::DestroyContext(ctx);
}

// simplified_line: checked against the definition by brute force. Every point left out is within
// tol of the kept line (its segment between the kept neighbours) and its half-width within tol
// of the one interpolated there; the ends stay; a curve sampled every ~2 px, as the portrait's
// are, loses most of its points at a quarter pixel; a corner is never cut.
TEST(SimplifiedLine, EveryPointLeftOutIsWithinTheToleranceOfTheKeptLine) {
  std::vector<ImVec2> p;
  std::vector<float> w;
  // An arc of radius 40 px sampled every 2 px, a sharp corner, a wavy tail with a width taper.
  for (int i = 0; i <= 60; ++i) {
    const float a = i * 2.0f / 40;
    p.emplace_back(100 + 40 * std::cos(a), 100 + 40 * std::sin(a)), w.push_back(2.0f);
  }
  const ImVec2 corner = p.back();
  for (int i = 1; i <= 40; ++i) {
    p.emplace_back(corner.x + 2.0f * i, corner.y + 3 * std::sin(i * 0.4f)), w.push_back(2.0f + 0.1f * i);
  }
  const int n = static_cast<int>(p.size());
  EXPECT_EQ(simplified_line(p, w, 0).size(), p.size()) << "tol 0 keeps every point";
  for (const float tol : {0.1f, 0.25f, 1.0f}) {
    const std::vector<int> keep = simplified_line(p, w, tol);
    ASSERT_GE(keep.size(), 2u);
    EXPECT_EQ(keep.front(), 0);
    EXPECT_EQ(keep.back(), n - 1);
    EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
    EXPECT_TRUE(std::find(keep.begin(), keep.end(), 60) != keep.end()) << "the corner is kept at " << tol;
    for (size_t k = 0; k + 1 < keep.size(); ++k) {
      const int a = keep[k], b = keep[k + 1];
      for (int i = a + 1; i < b; ++i) {
        EXPECT_LE(distance_to(p[i], {p[a], p[b]}, false), tol + 1e-4f) << "point " << i << " at " << tol;
        // The half-width interpolated at the nearest point of a–b (by brute force along it).
        float best = 1e30f, wt = 0;
        for (int s = 0; s <= 1000; ++s) {
          const float t = s / 1000.0f;
          const float d = std::hypot(p[a].x + t * (p[b].x - p[a].x) - p[i].x, p[a].y + t * (p[b].y - p[a].y) - p[i].y);
          if (d < best) best = d, wt = w[a] + t * (w[b] - w[a]);
        }
        EXPECT_LE(std::abs(wt - w[i]) / 2, tol + 0.01f) << "width at point " << i << " at " << tol;
      }
    }
    if (tol == 0.25f) {
      EXPECT_LT(keep.size(), p.size() / 2) << "a finely sampled curve loses most of its points";
    }
  }
}
