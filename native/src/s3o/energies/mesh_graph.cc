#include "s3o/energies/mesh_graph.h"

#include <algorithm>
#include <utility>

#include "s3o/core/error.h"

namespace s3o {

Eigen::MatrixXi mesh_edges(const Eigen::MatrixXi& F) {
  if (F.rows() > 0 && F.cols() != 3) throw InputError("faces must be an M x 3 matrix");
  if (F.rows() > 0 && F.minCoeff() < 0) throw InputError("a face has a negative vertex index");
  std::vector<std::pair<int, int>> e;
  e.reserve(3 * F.rows());
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a != b) e.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  Eigen::MatrixXi out(e.size(), 2);
  for (size_t k = 0; k < e.size(); ++k) out.row(k) << e[k].first, e[k].second;
  return out;
}

std::vector<std::vector<int>> vertex_neighbors(const Eigen::MatrixXi& F, int num_vertices) {
  const Eigen::MatrixXi E = mesh_edges(F);
  if (E.rows() > 0 && E.maxCoeff() >= num_vertices)
    throw InputError("a face refers to a vertex that does not exist");
  std::vector<std::vector<int>> out(num_vertices);
  for (int k = 0; k < E.rows(); ++k) {
    out[E(k, 0)].push_back(E(k, 1));
    out[E(k, 1)].push_back(E(k, 0));
  }
  for (auto& n : out) std::sort(n.begin(), n.end());
  return out;
}

}  // namespace s3o
