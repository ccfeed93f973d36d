#pragma once
// Portrait CSV: header x0,y0,x1,y1,…; one portrait (1×2P, cm) a row.
#include <Eigen/Core>
#include <ostream>
#include <string>
#include <vector>

namespace mien {

/// Reads portraits (#rows×2P). Throws InvalidInput naming the file and line when the header
/// is not x0,y0,… or a row has the wrong width or a bad number.
Eigen::MatrixXd read_portraits(const std::string& path);
Eigen::MatrixXd parse_portraits(const std::string& text, const std::string& name);

/// Writes portraits atomically.
void write_portraits(const std::string& path, const Eigen::MatrixXd& P);

/// Writes vertices of several poses as raw little-endian float32 [rows][#V][3] atomically.
void write_vertices_f32(const std::string& path, const std::vector<Eigen::MatrixXd>& poses);

/// Appends one pose (#V×3) as little-endian float32 to a stream: solve streams its rows this
/// way instead of holding every pose (1.2 GB for a 1,891-row take).
void write_vertices_f32_row(std::ostream& out, const Eigen::MatrixXd& V);

/// Reads a float32 vertex file written by write_vertices_f32; `num_vertices` gives the shape.
std::vector<Eigen::MatrixXd> read_vertices_f32(const std::string& path, int num_vertices);

}  // namespace mien
