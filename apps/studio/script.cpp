#include "script.h"

#include <GLFW/glfw3.h>  // key codes only: nothing here calls GLFW

#include <algorithm>
#include <cctype>
#include <map>
#include <nlohmann/json.hpp>

#include "app_state.h"
#include "mien/core/errors.h"

namespace mien::studio {

using nlohmann::json;

void resolve_target(const ScriptTarget& t, const AppState& s, double mx, double my, double& x, double& y) {
  switch (t.kind) {
    case ScriptTarget::Pixels:
      x = t.x, y = t.y;
      return;
    case ScriptTarget::Relative:
      x = mx + t.x, y = my + t.y;
      return;
    case ScriptTarget::Widget: {
      const auto it = s.widgets.find(t.widget);
      if (it == s.widgets.end()) throw InvalidInput("script: no widget '" + t.widget + "' on screen");
      x = it->second.x + t.x * it->second.w;
      y = it->second.y + t.y * it->second.h;
      return;
    }
    case ScriptTarget::Point: {
      if (t.point < 0 || t.point >= s.db->num_points())
        throw InvalidInput("script: no portrait point " + std::to_string(t.point));
      const Eigen::Vector2d p = point_on_screen(s, t.point);
      x = p.x() + t.x, y = p.y() + t.y;
      return;
    }
  }
}

}  // namespace mien::studio
