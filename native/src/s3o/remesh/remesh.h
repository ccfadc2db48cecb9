// Even resampling of triangle meshes (the paper's "Even Resampling", used after the
// coarse mesh is extracted and every so often in the fine phase) and the checks that a
// mesh is a closed 2-manifold, both through CGAL's Polygon_mesh_processing.
//
// Meshes are libigl-style: V is N x 3 double (vertex positions), F is M x 3 int (vertex
// indices of each triangle, counter-clockwise seen from outside).
#pragma once

#include <Eigen/Core>

namespace s3o {

struct RemeshOptions {
  // Rounds of split / collapse / flip / smooth (CGAL isotropic_remeshing).
  int iterations = 5;
  // After a first pass the edge length is corrected once or more so that the vertex
  // count lands within this fraction of the target.
  double count_tolerance = 0.1;
  int max_passes = 3;
  // A pass whose result intersects itself (and the input does not) is retried up to
  // max_fold_retries more times, its edge length times fold_shrink each time: a result
  // without a fold wins over one with, the count coming second.
  int max_fold_retries = 3;
  double fold_shrink = 0.85;

  void Check() const;  // throws InputError naming the setting at fault
};

// Remeshes (V, F) isotropically to about `target_vertices` evenly spread vertices on the
// same surface. The input must be a closed, consistently oriented 2-manifold; the output
// is one as well, oriented like the input. Throws InputError for a bad input mesh or a
// target below 20 vertices.
void remesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int target_vertices,
            Eigen::MatrixXd& V_out, Eigen::MatrixXi& F_out, const RemeshOptions& options = {});

struct MeshReport {
  int vertices = 0, faces = 0;
  bool polygon_mesh = false;       // every edge has at most two faces, consistently oriented, vertices manifold
  bool closed = false;             // no border edges (watertight)
  bool outward = false;            // closed and the faces' normals point outward
  bool self_intersecting = false;  // checked only when asked
  int components = 0;              // connected components
  int euler_characteristic = 0;    // V - E + F; 2 for a closed surface of genus 0
  double area = 0;
  double volume = 0;               // signed: positive for an outward-oriented closed mesh
  double min_edge = 0, mean_edge = 0, max_edge = 0;

  // A closed, oriented, outward-facing, self-intersection-free 2-manifold in one piece.
  bool watertight_manifold() const {
    return polygon_mesh && closed && outward && !self_intersecting && components == 1;
  }
};

// What (V, F) is; never throws for a bad mesh, only reports it.
MeshReport inspect_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                        bool check_self_intersections = true);

}  // namespace s3o
