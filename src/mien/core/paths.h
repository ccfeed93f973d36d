#pragma once
// Where mien finds its data and keeps its own files, decided at run time (a moved or
// installed build still works): environment first, then beside the executable, then the
// source tree the binary was built from.
#include <string>

namespace mien {

/// Returns the folder holding the running executable ("" when it cannot be told).
std::string executable_dir();

/// Returns the default data folder (face kit, takes): $MIEN_DATA (or $MIEN_DATA_DIR), else
/// the first of EXE/data, EXE/../data, EXE/../share/mien/data, SOURCE/data that exists,
/// else SOURCE/data (so the error names where it looked last).
std::string default_data_dir();

/// Returns the layouts folder: $MIEN_LAYOUT_DIR, else EXE/../layouts, EXE/../share/mien/layouts,
/// SOURCE/layouts (first that exists).
std::string default_layout_dir();

/// Returns mien's per-user folder for its own files (default database, autosave, sessions):
/// $XDG_DATA_HOME/mien, else ~/.local/share/mien. Not created.
std::string user_data_dir();

}  // namespace mien
