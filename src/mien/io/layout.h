#pragma once
// Layouts: which mesh vertices are the virtual markers or the portrait control points, and the
// region, curve and mirror partner of each. They are CSV data files under layouts/.
#include "mien/core/paths.h"  // default_layout_dir()
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace mien {

struct LayoutPoint {
  std::string name;
  int vertex = -1;      ///< vertex id in the face kit's mesh.
  std::string region;   ///< e.g. "left_eye", "upper_lip" (portrait) or "cheek" (markers).
  std::string curve;    ///< polyline this point lies on, in drawing order (portrait only).
  bool closed = false;  ///< the curve is a closed loop.
  int mirror = -1;      ///< index of the point mirrored across x = 0 (itself on the midline), -1: none.
  bool stable = false;  ///< barely moves with expression: used for rigid alignment (markers).
  int line = 0;         ///< line of the layout file it was read from (for messages).
};

struct Layout {
  std::string source;  ///< the file's text, kept verbatim so a database can embed it.
  std::vector<LayoutPoint> points;
  std::string name;    ///< the file it was read from (for messages).

  int size() const { return static_cast<int>(points.size()); }
  /// Returns the vertex id of every point, in layout order.
  std::vector<int> vertices() const;
  /// Returns the index of the point called `name`, or nullopt when the layout has none (a caller
  /// that needs the point throws its own error; one that can do without it falls back).
  std::optional<int> index_of(std::string_view name) const;
  /// Returns the indices of the points in `region`, in layout order.
  std::vector<int> in_region(const std::string& region) const;
  /// Returns the distinct region names in order of first appearance.
  std::vector<std::string> regions() const;
  /// Throws InvalidInput naming the file, line and point when a vertex id is not below `num_vertices`.
  void check_vertices(int num_vertices) const;
};

/// Reads a layout CSV (`#` comments; header naming at least index,name,vertex,region).
/// Throws InvalidInput naming the file and line on malformed content or bad mirror indices.
Layout read_layout(const std::string& path);
Layout parse_layout(const std::string& text, const std::string& name);

/// Throws InvalidInput naming the file when `L` is not a portrait layout: every portrait point
/// lies on a curve (a "curve" column), which a marker or landmark layout does not have. Catches
/// one layout given for the other (--portrait-layout layouts/markers.csv).
void check_portrait_layout(const Layout& L);
/// Throws InvalidInput naming the file when `L` is not a marker layout: at least 3 points marked
/// stable (the head's rigid alignment needs them), which a portrait layout does not have.
void check_marker_layout(const Layout& L);


}  // namespace mien
