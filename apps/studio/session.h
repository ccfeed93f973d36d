#pragma once
// Session files (JSON: portrait, faces, toggles, camera) and the --state-out report.
#include <nlohmann/json.hpp>
#include <string>

#include "app_state.h"

namespace mien::studio {

/// The most faces a session may hold (each face costs a deformation per edit).
inline constexpr int kMaxSessionFaces = 16;

/// Returns the session of a state: {"format":"mien-studio-session","version":1,"portrait":[2P cm],
/// "faces":[{"name","identity":[…]}],"toggles":{…},"pinned":[point indices],"camera":{…}}.
nlohmann::json session_json(const AppState& s);

/// Parses a session into a document (and camera); throws InvalidInput naming `name` and what
/// is wrong (not JSON, wrong format, a portrait of the wrong size, non-finite or out-of-range
/// numbers, more than kMaxSessionFaces faces, a value of the wrong type…).
Document parse_session(const nlohmann::json& j, const AppState& s, const std::string& name, Camera* camera = nullptr);
/// The same for a database of `num_points` portrait points and a kit of `num_identities`
/// identity coefficients (what the fuzz target drives).
Document parse_session(const nlohmann::json& j, int num_points, int num_identities, const std::string& name,
                       Camera* camera = nullptr);

/// Writes the session atomically to `path`, keeping the previous version as `path`.bak.
void save_session(const AppState& s, const std::string& path);

/// Reads a session file as JSON; throws IoError (unreadable) or InvalidInput (not JSON, a
/// number out of double's range) naming the file.
nlohmann::json read_session_json(const std::string& path);

/// Reads a session file and makes it the document (one undo step). Throws IoError when the file
/// cannot be read, InvalidInput when it is not a valid session; the state is unchanged then.
void open_session(AppState& s, const std::string& path);

/// mien-studio --session PATH: opens PATH (as open_session) when it exists; when nothing is there
/// yet (a first run, `--session ~/.local/share/mien/autosave.json` before any autosave), starts a
/// new session that Ctrl+S saves to PATH. The notice says which. Anything else that cannot be
/// read (a folder, no permission) or is not a session throws as open_session does.
void open_session_at_start(AppState& s, const std::string& path);

/// Returns an autosave path this studio instance holds alone: `requested` when no other running
/// instance holds it, else `requested` with -2, -3, … before the extension. The claim is an
/// flock on a `.lock` file beside it, held until the process exits (a crash releases it).
std::string claim_autosave_path(const std::string& requested);

/// Refuses, before any work, an output the studio could not write: `path` (a file, or a folder
/// when `folder`) must be creatable under the nearest folder on its way that exists, which must
/// be a folder we may write in; a folder output must not be a file, a file output not a folder.
/// Throws InvalidInput as "OPTION PATH: afile is not a folder" (one line, the CLI's wording).
void refuse_unwritable_output(const std::string& option, const std::string& path, bool folder);

/// Returns the final-state report of --state-out: the session plus the selection, the screen
/// positions of the portrait points and of a few face vertices, the panels' rectangles, the
/// last query (time, frames, weights, distance, far and its warning, the ghost's distance), the
/// default face's ARKit weights by name ("arkit_weights") and the undo depth.
nlohmann::json state_json(const AppState& s);

}  // namespace mien::studio
