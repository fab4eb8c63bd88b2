// ComponentMatcher must give the same optimum as one dense assignment.
#include "eval/component_matcher.h"

#include <gtest/gtest.h>

#include <random>

using namespace cuetrack;

namespace {

double edge_cost(const std::vector<AssignmentEdge>& edges, int r, int c) {
  for (const auto& e : edges)
    if (e.r == r && e.c == c) return e.cost;
  return CostMatrix::kForbidden;
}

}  // namespace

TEST(ComponentMatcher, RowLeftWithAFillPairStaysUnmatched) {
  // Rows A=0, B=1, C=2; columns r1=0, r2=1, r3=2. B and C only overlap r1.
  // Best total: A-r2 (or r3) + B-r1 (or C-r1) = -1.5 > A-r1 alone. The full
  // 3x3 solve gives the third row a fill pair; it must be reported as -1.
  const std::vector<AssignmentEdge> edges = {{0, 0, -1.0}, {0, 1, -0.6}, {0, 2, -0.6}, {1, 0, -0.9}, {2, 0, -0.9}};
  ComponentMatcher m;
  const auto& a = m.solve(3, 3, edges, 0.0);
  int matched = 0;
  double total = 0;
  for (int r = 0; r < 3; ++r) {
    if (a[std::size_t(r)] < 0) continue;
    ++matched;
    const double c = edge_cost(edges, r, a[std::size_t(r)]);
    ASSERT_TRUE(std::isfinite(c)) << "row " << r << " got a non-edge column " << a[std::size_t(r)];
    total += c;
  }
  EXPECT_EQ(matched, 2);
  EXPECT_DOUBLE_EQ(total, -1.5);
}

TEST(ComponentMatcher, SameOptimumAsOneDenseSolveOnRandomSparseProblems) {
  std::mt19937 rng(7);
  ComponentMatcher m;
  for (int trial = 0; trial < 2000; ++trial) {
    const int nr = 1 + int(rng() % 9), nc = 1 + int(rng() % 9);
    const bool forbid = trial % 2 == 0;
    const double density = 0.1 + 0.4 * double(rng() % 100) / 100.0;
    std::vector<AssignmentEdge> edges;
    CostMatrix dense(std::size_t(nr), std::size_t(nc), forbid ? CostMatrix::kForbidden : 0.0);
    for (int r = 0; r < nr; ++r)
      for (int c = 0; c < nc; ++c) {
        if (double(rng() % 1000) / 1000.0 >= density) continue;
        const double u = double(rng() % 100000) / 100000.0;
        const double cost = forbid ? 0.5 * u : -(0.5 + 0.5 * u);  // 1-IoU, or -IoU, as the evaluator uses them
        edges.push_back({r, c, cost});
        dense.at(std::size_t(r), std::size_t(c)) = cost;
      }
    const auto& a = m.solve(std::size_t(nr), std::size_t(nc), edges, forbid ? CostMatrix::kForbidden : 0.0);
    const auto d = solve_assignment(dense);
    int n_ours = 0, n_dense = 0;
    double c_ours = 0, c_dense = 0;
    std::vector<char> used(std::size_t(nc), 0);
    for (int r = 0; r < nr; ++r) {
      if (a[std::size_t(r)] >= 0) {
        const double c = edge_cost(edges, r, a[std::size_t(r)]);
        ASSERT_TRUE(std::isfinite(c)) << "trial " << trial;
        ASSERT_FALSE(used[std::size_t(a[std::size_t(r)])]) << "trial " << trial;
        used[std::size_t(a[std::size_t(r)])] = 1;
        ++n_ours, c_ours += c;
      }
      if (d[std::size_t(r)] >= 0) {
        const double c = dense.at(std::size_t(r), std::size_t(d[std::size_t(r)]));
        if (c != 0.0 || forbid) ++n_dense;  // a fill pair (cost 0) is no match
        c_dense += c;
      }
    }
    if (forbid) {
      EXPECT_EQ(n_ours, n_dense) << "trial " << trial;
    }
    EXPECT_NEAR(c_ours, c_dense, 1e-9) << "trial " << trial << " forbid " << forbid;
  }
}
