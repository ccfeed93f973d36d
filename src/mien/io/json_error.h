#pragma once
// A JSON parse error as a person reads it: nlohmann's "[json.exception.parse_error.101] parse
// error at line 1, column 1: syntax error while parsing value - invalid literal; last read: 'h'"
// without its bracketed id and "parse error at " ("line 1, column 1: syntax error …").
#include <string>

namespace mien {

inline std::string json_error_text(const std::string& what) {
  std::string s = what;
  if (s.rfind("[json.exception.", 0) == 0)
    if (const auto close = s.find("] "); close != std::string::npos) s = s.substr(close + 2);
  for (const char* lead : {"parse error at ", "parse error: "})
    if (s.rfind(lead, 0) == 0) s = s.substr(std::string(lead).size());
  return s;
}

}  // namespace mien
