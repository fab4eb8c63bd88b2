#include "core/hungarian.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

using cuetrack::AssignmentSolver;
using cuetrack::CostMatrix;
using cuetrack::solve_assignment;

namespace {

struct Best {
  int size = -1;
  double cost = 0;
};

// Exhaustive search: the maximum number of allowed pairs, then the minimum cost.
void brute(const CostMatrix& m, std::size_t r, std::vector<char>& used, int size, double cost, Best& best) {
  if (r == m.rows) {
    if (size > best.size || (size == best.size && cost < best.cost - 1e-9)) best = {size, cost};
    return;
  }
  brute(m, r + 1, used, size, cost, best);  // row r unassigned
  for (std::size_t c = 0; c < m.cols; ++c) {
    if (used[c] || !std::isfinite(m.at(r, c))) continue;
    used[c] = 1;
    brute(m, r + 1, used, size + 1, cost + m.at(r, c), best);
    used[c] = 0;
  }
}

void check_against_brute_force(const CostMatrix& m, const std::vector<int>& got) {
  ASSERT_EQ(got.size(), m.rows);
  std::vector<char> seen(m.cols, 0);
  int size = 0;
  double cost = 0;
  for (std::size_t r = 0; r < m.rows; ++r) {
    if (got[r] < 0) continue;
    ASSERT_LT(std::size_t(got[r]), m.cols);
    ASSERT_FALSE(seen[got[r]]) << "column assigned twice";
    seen[got[r]] = 1;
    ASSERT_TRUE(std::isfinite(m.at(r, got[r]))) << "forbidden pair assigned";
    ++size;
    cost += m.at(r, got[r]);
  }
  std::vector<char> used(m.cols, 0);
  Best best;
  brute(m, 0, used, 0, 0.0, best);
  EXPECT_EQ(size, best.size);
  EXPECT_NEAR(cost, best.cost, 1e-9);
}

}  // namespace

TEST(Hungarian, EmptyMatrices) {
  EXPECT_TRUE(solve_assignment(CostMatrix(0, 5)).empty());
  EXPECT_EQ(solve_assignment(CostMatrix(3, 0)), std::vector<int>(3, -1));
}

TEST(Hungarian, KnownSquareCase) {
  CostMatrix m(3, 3);
  m.cost = {4, 1, 3, 2, 0, 5, 3, 2, 2};
  // Optimum: (0,1)=1, (1,0)=2, (2,2)=2 -> 5.
  EXPECT_EQ(solve_assignment(m), (std::vector<int>{1, 0, 2}));
}

TEST(Hungarian, AllForbiddenAssignsNothing) {
  CostMatrix m(2, 3, CostMatrix::kForbidden);
  EXPECT_EQ(solve_assignment(m), std::vector<int>(2, -1));
}

TEST(Hungarian, PrefersMorePairsOverCheaperFewer) {
  // Row 0 could take column 0 cheaply, but then row 1 (only allowed on 0) is left out.
  CostMatrix m(2, 2, CostMatrix::kForbidden);
  m.at(0, 0) = 0.0;
  m.at(0, 1) = 100.0;
  m.at(1, 0) = 50.0;
  EXPECT_EQ(solve_assignment(m), (std::vector<int>{1, 0}));
}

TEST(Hungarian, RandomMatricesMatchBruteForce) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> cost(-5.0, 10.0);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  AssignmentSolver solver;  // reused on purpose: buffers must not leak state
  for (int trial = 0; trial < 600; ++trial) {
    const std::size_t rows = 1 + rng() % 6, cols = 1 + rng() % 6;
    const double forbid_p = (trial % 3) * 0.3;  // 0, 0.3, 0.6
    CostMatrix m(rows, cols);
    for (auto& c : m.cost) c = coin(rng) < forbid_p ? CostMatrix::kForbidden : cost(rng);
    if (trial % 7 == 0)  // integer costs with many ties
      for (auto& c : m.cost)
        if (std::isfinite(c)) c = std::round(c);
    SCOPED_TRACE("trial " + std::to_string(trial));
    check_against_brute_force(m, solver.solve(m));
  }
}

TEST(Hungarian, NanIsForbidden) {
  CostMatrix m(1, 2);
  m.at(0, 0) = std::nan("");
  m.at(0, 1) = 3.0;
  EXPECT_EQ(solve_assignment(m), (std::vector<int>{1}));
}

namespace {

// Exhaustive search for solve(m, u): minimum of (pair costs + u per row left unassigned).
void brute_unmatched(const CostMatrix& m, double u, std::size_t r, std::vector<char>& used, double cost, double& best) {
  if (r == m.rows) {
    best = std::min(best, cost);
    return;
  }
  brute_unmatched(m, u, r + 1, used, cost + u, best);
  for (std::size_t c = 0; c < m.cols; ++c) {
    if (used[c] || !std::isfinite(m.at(r, c))) continue;
    used[c] = 1;
    brute_unmatched(m, u, r + 1, used, cost + m.at(r, c), best);
    used[c] = 0;
  }
}

}  // namespace

TEST(HungarianUnmatchedCost, OneSurePairBeatsTwoWeakOnes) {
  // Row 0 fits column 0 well (0.05); rows 0 and 1 could both be matched weakly
  // (0.35 + 0.35). Plain solve() maximises the number of pairs and takes the two
  // weak ones; with an unassigned row costing 0.4, one sure pair (0.05 + 0.4) wins.
  CostMatrix m(2, 2, CostMatrix::kForbidden);
  m.at(0, 0) = 0.05;
  m.at(0, 1) = 0.35;
  m.at(1, 0) = 0.35;
  AssignmentSolver s;
  EXPECT_EQ(s.solve(m), (std::vector<int>{1, 0}));
  EXPECT_EQ(s.solve(m, 0.4), (std::vector<int>{0, -1}));
}

TEST(HungarianUnmatchedCost, PairsDearerThanLeavingTheRowAreNeverAssigned) {
  CostMatrix m(1, 2);
  m.at(0, 0) = 0.9;
  m.at(0, 1) = 0.7;
  AssignmentSolver s;
  EXPECT_EQ(s.solve(m, 0.5), (std::vector<int>{-1}));
  EXPECT_EQ(s.solve(m, 0.8), (std::vector<int>{1}));
  EXPECT_EQ(s.solve(CostMatrix(0, 3), 0.5).size(), 0u);
  EXPECT_EQ(s.solve(CostMatrix(2, 0), 0.5), (std::vector<int>(2, -1)));
}

TEST(HungarianUnmatchedCost, RandomMatricesMatchBruteForce) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> cost(0.0, 1.0);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  AssignmentSolver solver;
  for (int trial = 0; trial < 400; ++trial) {
    const std::size_t rows = 1 + rng() % 5, cols = 1 + rng() % 5;
    const double u = 0.2 + 0.6 * coin(rng);
    CostMatrix m(rows, cols);
    for (auto& c : m.cost) c = coin(rng) < 0.3 ? CostMatrix::kForbidden : cost(rng);
    SCOPED_TRACE("trial " + std::to_string(trial));
    const std::vector<int>& got = solver.solve(m, u);
    ASSERT_EQ(got.size(), rows);
    std::vector<char> seen(cols, 0);
    double total = 0;
    for (std::size_t r = 0; r < rows; ++r) {
      if (got[r] < 0) {
        total += u;
        continue;
      }
      ASSERT_FALSE(seen[std::size_t(got[r])]);
      seen[std::size_t(got[r])] = 1;
      ASSERT_TRUE(std::isfinite(m.at(r, std::size_t(got[r]))));
      total += m.at(r, std::size_t(got[r]));
    }
    std::vector<char> used(cols, 0);
    double best = 1e300;
    brute_unmatched(m, u, 0, used, 0.0, best);
    EXPECT_NEAR(total, best, 1e-9);
  }
}
