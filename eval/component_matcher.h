// Sparse assignment, solved one connected component of the pair graph at a
// time. Used by every matching step of the evaluator: per frame, the pairs
// that can match are few (a person overlaps a handful of boxes), so a
// 200-person frame costs about linear time instead of a 200 x 200 Hungarian.
#pragma once

#include <cstddef>
#include <vector>

#include "core/hungarian.h"

namespace cuetrack {

struct AssignmentEdge {
  int r = 0, c = 0;  // row < rows, column < cols; each (r, c) at most once
  double cost = 0;   // finite
};

// Inside a component, pairs that are not edges cost `fill`:
//   * CostMatrix::kForbidden: the CLEAR rule of core/hungarian.h (most
//     pairs, then least cost);
//   * 0.0 with edge costs <= 0: TrackEval's rule (linear_sum_assignment on a
//     full matrix that is 0 off the edges, i.e. maximum total -cost).
// Both optima decompose exactly over connected components. Only edges are
// reported: a row that the full solve would give a fill pair stays -1.
class ComponentMatcher {
 public:
  // Returns, for every row, its column or -1. Valid until the next call.
  const std::vector<int>& solve(std::size_t rows, std::size_t cols, const std::vector<AssignmentEdge>& edges,
                                double fill);

 private:
  int find(int x);
  void unite(int a, int b);
  struct Members {
    std::vector<int> rows, cols;
  };
  std::vector<int> parent_, comp_, local_, row_to_col_;
  std::vector<char> is_edge_;
  std::vector<Members> members_;
  std::vector<std::vector<std::size_t>> edges_of_;
  AssignmentSolver solver_;
  CostMatrix cm_;
};

}  // namespace cuetrack
