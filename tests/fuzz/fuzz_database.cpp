// libFuzzer target: the database file after its checksum. The input is the payload (sections);
// the harness writes the header with the right size and CRC-32, so the fuzzer reaches the
// section readers and the consistency checks instead of stopping at "checksum mismatch".
// A database that loads must be safe to query: the steps of a match run on it.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "mien/core/errors.h"
#include "mien/database/database.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char magic[8] = {'M', 'I', 'E', 'N', 'D', 'B', '\r', '\n'};
  std::string bytes(magic, 8);
  const uint32_t version = 1;
  const uint64_t n = size;
  const uint32_t crc = static_cast<uint32_t>(crc32_z(0L, data, size));
  bytes.append(reinterpret_cast<const char*>(&version), 4);
  bytes.append(reinterpret_cast<const char*>(&n), 8);
  bytes.append(reinterpret_cast<const char*>(&crc), 4);
  bytes.append(reinterpret_cast<const char*>(data), size);
  try {
    const mien::Database db = mien::parse_database(bytes, "fuzz.db");
    // What match_portrait does: project, search, blend the frames' weights and markers.
    for (const Eigen::RowVectorXd& q : {Eigen::RowVectorXd(db.neutral_portrait), Eigen::RowVectorXd(db.frames.portraits.row(db.size() - 1))}) {
      const mien::Neighbors nb = db.tree().query(db.pca.project(q), 3);
      const std::vector<double> w = mien::idw_weights(nb.distance);
      (void)mien::blend_rows(db.frames.weights, nb.index, w);
      (void)mien::blend_rows(db.frames.markers, nb.index, w);
    }
  } catch (const mien::InvalidInput&) {
  } catch (const mien::SolverError&) {
  }
  return 0;
}
