// Optimal rectangular assignment (Hungarian method, shortest augmenting
// paths with potentials, O(n^2 m)).
//
// Semantics, relied on by the tracker and the evaluator alike:
//   * a pair whose cost is +infinity (or NaN) is forbidden and never assigned;
//   * among all matchings that use only allowed pairs, the solver returns one
//     of maximum size, and among those one of minimum total cost.
// Rows and columns may differ in number; either may be zero.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

namespace cuetrack {

// Row-major cost matrix. Plain data: fill `cost` (rows*cols) directly.
struct CostMatrix {
  std::size_t rows = 0;
  std::size_t cols = 0;
  std::vector<double> cost;

  CostMatrix() = default;
  CostMatrix(std::size_t r, std::size_t c, double fill = 0.0) : rows(r), cols(c), cost(r * c, fill) {}
  double& at(std::size_t r, std::size_t c) { return cost[r * cols + c]; }
  double at(std::size_t r, std::size_t c) const { return cost[r * cols + c]; }

  static constexpr double kForbidden = std::numeric_limits<double>::infinity();
};

// Returns, for every row, the column assigned to it or -1.
std::vector<int> solve_assignment(const CostMatrix& m);

// Reusable solver: keeps its work buffers between calls so that the hot
// path of a tracker does not allocate once warmed up.
class AssignmentSolver {
 public:
  // Result for row r in rows_to_cols()[r] (-1: unassigned). Valid until the next call.
  const std::vector<int>& solve(const CostMatrix& m);
  // Minimum total cost where a row left unassigned costs `unmatched_cost`
  // (finite): the number of matches is not maximised first, so one sure
  // pair beats two weak ones, and a pair costing more than `unmatched_cost`
  // is never assigned. Same result layout as solve().
  const std::vector<int>& solve(const CostMatrix& m, double unmatched_cost);
  const std::vector<int>& rows_to_cols() const { return row_to_col_; }

 private:
  CostMatrix padded_;         // m plus one "unassigned" column per row (solve with unmatched_cost)
  std::vector<double> work_;  // square-or-wide, finite cost matrix
  std::vector<double> u_, v_, minv_;
  std::vector<int> p_, way_, row_to_col_;
  std::vector<char> used_;
};

}  // namespace cuetrack
