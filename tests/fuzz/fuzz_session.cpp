// libFuzzer target: studio session JSON, as open_session reads it (JSON, then parse_session
// for the default database's 71 points and the kit's 100 identities, and its photo).
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "mien/core/errors.h"
#include "session.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(data, data + size);
  } catch (const nlohmann::json::exception&) {  // open_session turns these into InvalidInput
    return 0;
  }
  try {
    mien::studio::Camera cam;
    (void)mien::studio::parse_session(j, 71, 100, "fuzz.json", &cam);
    if (j.contains("photo")) (void)mien::studio::parse_session_photo(j["photo"], "fuzz.json");  // as open_session does
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
