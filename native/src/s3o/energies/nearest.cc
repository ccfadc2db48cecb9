#include "s3o/energies/nearest.h"

#include <functional>

#include <nanoflann.hpp>

#include "s3o/core/error.h"

namespace s3o {

std::vector<int> nearest_neighbors(const Eigen::MatrixXd& points, const Eigen::MatrixXd& queries,
                                   std::vector<double>* squared_distances) {
  const int Q = static_cast<int>(queries.rows());
  std::vector<int> out(Q, -1);
  if (squared_distances) squared_distances->assign(Q, 0.0);
  if (points.rows() == 0 || Q == 0) return out;
  if (points.cols() != queries.cols() || points.cols() < 1 || points.cols() > 3)
    throw InputError("nearest neighbours need points and queries of the same dimension (1 to 3)");
  if (!points.allFinite() || !queries.allFinite())
    throw InputError("nearest neighbours need finite coordinates");
  using Tree = nanoflann::KDTreeEigenMatrixAdaptor<Eigen::MatrixXd>;
  const Tree tree(static_cast<size_t>(points.cols()), std::cref(points), 10);
  for (int q = 0; q < Q; ++q) {
    const Eigen::VectorXd x = queries.row(q).transpose();
    Eigen::Index index = -1;
    double d2 = 0;
    tree.query(x.data(), 1, &index, &d2);
    out[q] = static_cast<int>(index);
    if (squared_distances) (*squared_distances)[q] = d2;
  }
  return out;
}

}  // namespace s3o
