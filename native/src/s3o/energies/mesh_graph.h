// The mesh's edge graph, for the terms that couple neighbouring vertices.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace s3o {

// Unique undirected edges of the triangles F (M x 3): E x 2, (i, j) with i < j, sorted.
// Throws InputError for negative indices.
Eigen::MatrixXi mesh_edges(const Eigen::MatrixXi& F);

// The neighbours of each of the N vertices (ascending), from the edges of F.
// Throws InputError for indices outside [0, N).
std::vector<std::vector<int>> vertex_neighbors(const Eigen::MatrixXi& F, int num_vertices);

}  // namespace s3o
