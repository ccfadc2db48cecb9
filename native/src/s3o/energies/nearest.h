// Exact nearest neighbours through a nanoflann k-d tree (deterministic: ties go to the
// tree's order, which depends only on the input).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace s3o {

// For each row of `queries` (Q x D), the index of the nearest row of `points` (M x D, the
// same D, 1 to 3 columns); -1 for every query when there are no points. `squared_distances`
// (Q) is filled when given.
std::vector<int> nearest_neighbors(const Eigen::MatrixXd& points, const Eigen::MatrixXd& queries,
                                   std::vector<double>* squared_distances = nullptr);

}  // namespace s3o
