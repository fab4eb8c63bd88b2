#include "core/hungarian.h"

#include <algorithm>
#include <cmath>

namespace cuetrack {
namespace {

bool allowed(double c) { return std::isfinite(c); }

}  // namespace

const std::vector<int>& AssignmentSolver::solve(const CostMatrix& m) {
  row_to_col_.assign(m.rows, -1);
  if (m.rows == 0 || m.cols == 0) return row_to_col_;

  // Work on an n x k problem with n <= k (transpose when rows > cols).
  const bool transposed = m.rows > m.cols;
  const std::size_t n = transposed ? m.cols : m.rows;
  const std::size_t k = transposed ? m.rows : m.cols;
  auto src = [&](std::size_t i, std::size_t j) { return transposed ? m.at(j, i) : m.at(i, j); };

  // Forbidden pairs get a cost M larger than any difference a full matching
  // of allowed pairs can make, so the optimum first maximises the number of
  // allowed pairs, then minimises their cost.
  double lo = 0, hi = 0;
  bool any = false;
  for (double c : m.cost) {
    if (!allowed(c)) continue;
    if (!any) lo = hi = c, any = true;
    lo = std::min(lo, c);
    hi = std::max(hi, c);
  }
  if (!any) return row_to_col_;
  const double big = (hi - lo + 1.0) * double(n + 1);
  work_.resize(n * k);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < k; ++j) {
      const double c = src(i, j);
      work_[i * k + j] = allowed(c) ? c - lo : big;
    }

  // Shortest augmenting path Hungarian (1-based potentials, column 0 is a sentinel).
  const double inf = std::numeric_limits<double>::infinity();
  u_.assign(n + 1, 0.0);
  v_.assign(k + 1, 0.0);
  p_.assign(k + 1, 0);
  way_.assign(k + 1, 0);
  for (std::size_t i = 1; i <= n; ++i) {
    p_[0] = int(i);
    std::size_t j0 = 0;
    minv_.assign(k + 1, inf);
    used_.assign(k + 1, 0);
    do {
      used_[j0] = 1;
      const std::size_t i0 = std::size_t(p_[j0]);
      double delta = inf;
      std::size_t j1 = 0;
      for (std::size_t j = 1; j <= k; ++j) {
        if (used_[j]) continue;
        const double cur = work_[(i0 - 1) * k + (j - 1)] - u_[i0] - v_[j];
        if (cur < minv_[j]) minv_[j] = cur, way_[j] = int(j0);
        if (minv_[j] < delta) delta = minv_[j], j1 = j;
      }
      for (std::size_t j = 0; j <= k; ++j) {
        if (used_[j]) {
          u_[std::size_t(p_[j])] += delta;
          v_[j] -= delta;
        } else {
          minv_[j] -= delta;
        }
      }
      j0 = j1;
    } while (p_[j0] != 0);
    do {
      const std::size_t j1 = std::size_t(way_[j0]);
      p_[j0] = p_[j1];
      j0 = j1;
    } while (j0 != 0);
  }

  for (std::size_t j = 1; j <= k; ++j) {
    if (p_[j] == 0) continue;
    const std::size_t i = std::size_t(p_[j]) - 1, c = j - 1;
    const std::size_t r = transposed ? c : i, col = transposed ? i : c;
    if (allowed(m.at(r, col))) row_to_col_[r] = int(col);
  }
  return row_to_col_;
}

const std::vector<int>& AssignmentSolver::solve(const CostMatrix& m, double unmatched_cost) {
  // Row r may take its own extra column at unmatched_cost: every row is then
  // assignable, the maximum matching has all rows, and its minimum cost is
  // the minimum of (sum of the real pairs' costs + unmatched_cost per row left).
  padded_.rows = m.rows;
  padded_.cols = m.cols + m.rows;
  padded_.cost.assign(padded_.rows * padded_.cols, CostMatrix::kForbidden);
  for (std::size_t r = 0; r < m.rows; ++r) {
    for (std::size_t c = 0; c < m.cols; ++c) padded_.at(r, c) = m.at(r, c);
    padded_.at(r, m.cols + r) = unmatched_cost;
  }
  solve(padded_);  // row_to_col_ has m.rows entries
  for (int& c : row_to_col_)
    if (c >= int(m.cols)) c = -1;
  return row_to_col_;
}

std::vector<int> solve_assignment(const CostMatrix& m) {
  AssignmentSolver s;
  return s.solve(m);
}

}  // namespace cuetrack
