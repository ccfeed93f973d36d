#include "redraw.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace mien::studio {

namespace {

// A box in display coordinates that grows by points.
struct Box {
  float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
  void add(const ImVec2& p) { x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y); }
  bool empty() const { return x1 < x0 || y1 < y0; }
};

// One triangle of a list, as the renderer sees it.
struct TriRef {
  const ImDrawVert* v[3];
  const ImVec4* clip;
  ImTextureID texture;
};

bool same_vertex(const ImDrawVert& a, const ImDrawVert& b) { return std::memcmp(&a, &b, sizeof(ImDrawVert)) == 0; }
bool same_clip(const ImVec4& a, const ImVec4& b) { return a.x == b.x && a.y == b.y && a.z == b.z && a.w == b.w; }

// Calls f(TriRef) for every triangle of a list, in draw order.
template <class Vtx, class Idx, class Cmds, class F>
void each_triangle(const Vtx& vtx, const Idx& idx, const Cmds& cmds, F&& f) {
  for (const auto& c : cmds)
    for (unsigned i = 0; i + 2 < c.count + 0u; i += 3) {
      TriRef t;
      for (int k = 0; k < 3; ++k) t.v[k] = &vtx[c.vtx_offset + idx[c.idx_offset + i + k]];
      t.clip = &c.clip;
      t.texture = c.texture;
      f(t);
    }
}

// Adds a triangle's box, clipped to its clip rectangle, to the list's dirty box.
void add_clipped(Box& b, const TriRef& t) {
  Box tb;
  for (const ImDrawVert* v : t.v) tb.add(v->pos);
  tb.x0 = std::max(tb.x0, t.clip->x), tb.y0 = std::max(tb.y0, t.clip->y);
  tb.x1 = std::min(tb.x1, t.clip->z), tb.y1 = std::min(tb.y1, t.clip->w);
  if (tb.empty()) return;
  b.add(ImVec2(tb.x0, tb.y0));
  b.add(ImVec2(tb.x1, tb.y1));
}

PixelRect to_pixels(const Box& b, const ImDrawData& dd, int w, int h) {
  const ImVec2 o = dd.DisplayPos, s = dd.FramebufferScale;
  PixelRect r;  // one pixel of margin: anti-aliased fringes and rounding
  r.x0 = std::max(0, static_cast<int>(std::floor((b.x0 - o.x) * s.x)) - 1);
  r.y0 = std::max(0, static_cast<int>(std::floor((b.y0 - o.y) * s.y)) - 1);
  r.x1 = std::min(w, static_cast<int>(std::ceil((b.x1 - o.x) * s.x)) + 1);
  r.y1 = std::min(h, static_cast<int>(std::ceil((b.y1 - o.y) * s.y)) + 1);
  return r;
}

bool overlap_or_touch(const PixelRect& a, const PixelRect& b) {
  return a.x0 <= b.x1 && b.x0 <= a.x1 && a.y0 <= b.y1 && b.y0 <= a.y1;
}

PixelRect hull(const PixelRect& a, const PixelRect& b) {
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

template <class Cmds>
bool same_cmds(const Cmds& a, const Cmds& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (!same_clip(a[i].clip, b[i].clip) || a[i].texture != b[i].texture || a[i].vtx_offset != b[i].vtx_offset ||
        a[i].idx_offset != b[i].idx_offset || a[i].count != b[i].count)
      return false;
  return true;
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

}  // namespace

std::vector<PixelRect> merge_rects(std::vector<PixelRect> rects, size_t max_rects) {
  rects.erase(std::remove_if(rects.begin(), rects.end(), [](const PixelRect& r) { return r.empty(); }), rects.end());
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < rects.size() && !merged; ++i)
      for (size_t j = i + 1; j < rects.size() && !merged; ++j)
        if (overlap_or_touch(rects[i], rects[j])) {
          rects[i] = hull(rects[i], rects[j]);
          rects.erase(rects.begin() + j);
          merged = true;
        }
  }
  if (rects.size() > max_rects) {
    PixelRect all = rects[0];
    for (const PixelRect& r : rects) all = hull(all, r);
    rects = {all};
  }
  return rects;
}

std::vector<PixelRect> RedrawTracker::update(const ImDrawData& dd) {
  const int w = static_cast<int>(dd.DisplaySize.x * dd.FramebufferScale.x);
  const int h = static_cast<int>(dd.DisplaySize.y * dd.FramebufferScale.y);
  // This frame's lists go into the storage of the frame before last (its capacity kept: the
  // library's and the portrait's lists are megabytes, and fresh ones cost page faults a frame).
  std::vector<List> now = std::move(spare_);
  now.resize(dd.CmdListsCount);
  for (int l = 0; l < dd.CmdListsCount; ++l) {
    const ImDrawList& src = *dd.CmdLists[l];
    List& L = now[l];
    L.owner = src._OwnerName ? src._OwnerName : "";
    L.vtx.assign(src.VtxBuffer.begin(), src.VtxBuffer.end());
    L.idx.assign(src.IdxBuffer.begin(), src.IdxBuffer.end());
    L.cmds.clear();
    for (const ImDrawCmd& c : src.CmdBuffer)
      if (!c.UserCallback) L.cmds.push_back({c.ClipRect, c.TextureId, c.VtxOffset, c.IdxOffset, c.ElemCount});
  }
  std::vector<PixelRect> dirty;
  bool same_order = valid_ && now.size() == lists_.size();
  for (size_t l = 0; same_order && l < now.size(); ++l) same_order = now[l].owner == lists_[l].owner;
  if (!valid_ || w != width_ || h != height_ || !same_order) {
    // Windows appeared, went or changed order: what is under them is unknown, redraw all.
    if (w > 0 && h > 0) dirty.push_back({0, 0, w, h});
  } else {
    for (size_t l = 0; l < now.size(); ++l) {
      // Byte for byte the same list (most windows, most frames): nothing of it changed.
      if (same_bytes(now[l].vtx, lists_[l].vtx) && same_bytes(now[l].idx, lists_[l].idx) &&
          same_cmds(now[l].cmds, lists_[l].cmds))
        continue;
      std::vector<TriRef> a, b;
      each_triangle(lists_[l].vtx, lists_[l].idx, lists_[l].cmds, [&](const TriRef& t) { a.push_back(t); });
      each_triangle(now[l].vtx, now[l].idx, now[l].cmds, [&](const TriRef& t) { b.push_back(t); });
      auto same = [](const TriRef& x, const TriRef& y) {
        return x.texture == y.texture && same_clip(*x.clip, *y.clip) && same_vertex(*x.v[0], *y.v[0]) &&
               same_vertex(*x.v[1], *y.v[1]) && same_vertex(*x.v[2], *y.v[2]);
      };
      Box box;
      if (a.size() == b.size()) {  // same count: compare place by place
        for (size_t i = 0; i < a.size(); ++i)
          if (!same(a[i], b[i])) add_clipped(box, a[i]), add_clipped(box, b[i]);
      } else {  // triangles came or went (a longer text): what lies between the equal ends
        const size_t n = std::min(a.size(), b.size());
        size_t p = 0, q = 0;
        while (p < n && same(a[p], b[p])) ++p;
        while (q < n - p && same(a[a.size() - 1 - q], b[b.size() - 1 - q])) ++q;
        for (size_t i = p; i < a.size() - q; ++i) add_clipped(box, a[i]);
        for (size_t i = p; i < b.size() - q; ++i) add_clipped(box, b[i]);
      }
      if (!box.empty()) dirty.push_back(to_pixels(box, dd, w, h));
    }
  }
  spare_ = std::move(lists_);
  lists_ = std::move(now);
  valid_ = true;
  width_ = w, height_ = h;
  return merge_rects(std::move(dirty));
}

PixelRect image_pixels(const ImDrawList& list, const ImDrawCmd& c, ImVec2 origin, ImVec2 scale, int fb_height) {
  if (c.UserCallback || c.ElemCount != 6) return {};
  ImVec2 v[6];
  for (unsigned i = 0; i < 6; ++i) {
    const unsigned e = c.IdxOffset + i;
    if (e >= static_cast<unsigned>(list.IdxBuffer.Size)) return {};
    const unsigned at = c.VtxOffset + list.IdxBuffer[e];
    if (at >= static_cast<unsigned>(list.VtxBuffer.Size)) return {};
    v[i] = list.VtxBuffer[at].pos;
  }
  float x0 = v[0].x, y0 = v[0].y, x1 = v[0].x, y1 = v[0].y;
  for (const ImVec2& p : v) x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  if (!(x1 > x0 && y1 > y0)) return {};
  // The box's corners 0..3 (bit 0: right, bit 1: bottom); each triangle three distinct ones.
  int tri[2] = {0, 0};  // corner bit sets
  for (int i = 0; i < 6; ++i) {
    const bool right = v[i].x == x1, bottom = v[i].y == y1;
    if ((!right && v[i].x != x0) || (!bottom && v[i].y != y0)) return {};  // not on a corner
    tri[i / 3] |= 1 << ((right ? 1 : 0) | (bottom ? 2 : 0));
  }
  auto bits = [](int m) { return (m & 1) + (m >> 1 & 1) + (m >> 2 & 1) + (m >> 3 & 1); };
  // Together they tile the box when they share exactly one diagonal (corners 0 and 3, or 1 and 2).
  const int shared = tri[0] & tri[1];
  if (bits(tri[0]) != 3 || bits(tri[1]) != 3 || (shared != 0b1001 && shared != 0b0110)) return {};
  // Whole pixels of the quad: a pixel whose square lies inside it is covered whatever the
  // rasteriser's rule for edges.
  const PixelRect quad{static_cast<int>(std::ceil((x0 - origin.x) * scale.x)), static_cast<int>(std::ceil((y0 - origin.y) * scale.y)),
                       static_cast<int>(std::floor((x1 - origin.x) * scale.x)), static_cast<int>(std::floor((y1 - origin.y) * scale.y))};
  // Inside the scissor Dear ImGui's OpenGL3 backend makes of the clip rectangle (truncated, in
  // GL's y-up pixels).
  const float cx0 = (c.ClipRect.x - origin.x) * scale.x, cy0 = (c.ClipRect.y - origin.y) * scale.y;
  const float cx1 = (c.ClipRect.z - origin.x) * scale.x, cy1 = (c.ClipRect.w - origin.y) * scale.y;
  if (cx1 <= cx0 || cy1 <= cy0) return {};
  const int sx = static_cast<int>(cx0), sw = static_cast<int>(cx1 - cx0);
  const int sy = static_cast<int>(static_cast<float>(fb_height) - cy1), sh = static_cast<int>(cy1 - cy0);
  const PixelRect scissor{sx, fb_height - sy - sh, sx + sw, fb_height - sy};
  const PixelRect r{std::max(quad.x0, scissor.x0), std::max(quad.y0, scissor.y0), std::min(quad.x1, scissor.x1),
                    std::min(quad.y1, scissor.y1)};
  return r.empty() ? PixelRect{} : r;
}

std::vector<PixelRect> subtract_rect(const PixelRect& a, const PixelRect& b) {
  const PixelRect i{std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
  if (a.empty()) return {};
  if (i.empty()) return {a};
  std::vector<PixelRect> out;
  if (a.y0 < i.y0) out.push_back({a.x0, a.y0, a.x1, i.y0});  // above, the whole width
  if (i.y1 < a.y1) out.push_back({a.x0, i.y1, a.x1, a.y1});  // below
  if (a.x0 < i.x0) out.push_back({a.x0, i.y0, i.x0, i.y1});  // left, beside b
  if (i.x1 < a.x1) out.push_back({i.x1, i.y0, a.x1, i.y1});  // right
  return out;
}

}  // namespace mien::studio
