#pragma once
// Session files (JSON: portrait, faces, toggles, camera) and the --state-out report.
#include <nlohmann/json.hpp>
#include <string>

#include "app_state.h"

namespace mien::studio {

/// Returns the session of a state: {"format":"mien-studio-session","version":1,"portrait":[2P cm],
/// "faces":[{"name","identity":[…]}],"toggles":{…},"camera":{…}}.
nlohmann::json session_json(const AppState& s);

/// Parses a session into a document (and camera); throws InvalidInput naming `name` and what
/// is wrong (not JSON, wrong format, a portrait of the wrong size, non-finite numbers…).
Document parse_session(const nlohmann::json& j, const AppState& s, const std::string& name, Camera* camera = nullptr);

/// Writes the session atomically to `path`.
void save_session(const AppState& s, const std::string& path);

/// Reads a session file and makes it the document (one undo step). Throws IoError when the file
/// cannot be read, InvalidInput when it is not a valid session; the state is unchanged then.
void open_session(AppState& s, const std::string& path);

/// Returns the final-state report of --state-out: the session plus the selection, the screen
/// positions of the portrait points and of a few face vertices, the panels' rectangles, the
/// last query (time, frames, weights, distance, far) and the undo depth.
nlohmann::json state_json(const AppState& s);

}  // namespace mien::studio
