#pragma once
// Little-endian binary serialisation with bounds-checked reads, for the database file.
#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "mien/core/errors.h"

namespace mien {

class BinaryWriter {
 public:
  void u32(uint32_t v) { raw(&v, 4); }
  void u64(uint64_t v) { raw(&v, 8); }
  void i32(int32_t v) { raw(&v, 4); }
  void f64(double v) { raw(&v, 8); }
  void str(const std::string& s) {
    u64(s.size());
    raw(s.data(), s.size());
  }
  void ints(const std::vector<int>& v) {
    u64(v.size());
    for (int x : v) i32(x);
  }
  void strings(const std::vector<std::string>& v) {
    u64(v.size());
    for (const auto& s : v) str(s);
  }
  /// A matrix as rows, cols, then column-major doubles.
  void matrix(const Eigen::MatrixXd& M) {
    u64(static_cast<uint64_t>(M.rows()));
    u64(static_cast<uint64_t>(M.cols()));
    raw(M.data(), sizeof(double) * M.size());
  }
  void raw(const void* p, size_t n) {
    if (n) buf_.append(static_cast<const char*>(p), n);
  }
  const std::string& bytes() const { return buf_; }

 private:
  std::string buf_;
};

class BinaryReader {
 public:
  /// Reads from `bytes`, which must outlive the reader.
  BinaryReader(const std::string& bytes, std::string what) : p_(bytes.data()), end_(p_ + bytes.size()), what_(std::move(what)) {}
  uint32_t u32() { uint32_t v; raw(&v, 4); return v; }
  uint64_t u64() { uint64_t v; raw(&v, 8); return v; }
  int32_t i32() { int32_t v; raw(&v, 4); return v; }
  double f64() { double v; raw(&v, 8); return v; }
  std::string str() {
    const uint64_t n = count(1);
    std::string s(p_, n);
    p_ += n;
    return s;
  }
  std::vector<int> ints() {
    std::vector<int> v(count(4));
    for (auto& x : v) x = i32();
    return v;
  }
  std::vector<std::string> strings() {
    std::vector<std::string> v(count(8));
    for (auto& s : v) s = str();
    return v;
  }
  Eigen::MatrixXd matrix() {
    const uint64_t r = u64(), c = u64();
    // Divide rather than multiply: r·c·8 wraps for sizes near 2^64.
    const uint64_t left = static_cast<uint64_t>(end_ - p_) / sizeof(double);
    if (r > (1ull << 31) || c > (1ull << 31) || (c && r > left / c))
      fail("matrix of " + std::to_string(r) + "×" + std::to_string(c) + " larger than the data left");
    Eigen::MatrixXd M(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
    raw(M.data(), sizeof(double) * M.size());
    return M;
  }
  void raw(void* out, size_t n) {
    if (static_cast<size_t>(end_ - p_) < n) fail("truncated");
    if (n == 0) return;  // an empty matrix has no data pointer: memcpy(nullptr, …, 0) is UB
    std::memcpy(out, p_, n);
    p_ += n;
  }
  bool done() const { return p_ == end_; }
  [[noreturn]] void fail(const std::string& why) const { throw InvalidInput(what_ + ": " + why); }

 private:
  // Reads an element count and checks that that many elements of `size` bytes can follow.
  uint64_t count(size_t size) {
    const uint64_t n = u64();
    if (n > static_cast<uint64_t>(end_ - p_) / size) fail("count larger than the data left");
    return n;
  }
  const char* p_;
  const char* end_;
  std::string what_;
};

}  // namespace mien
