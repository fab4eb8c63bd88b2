#include "eval/component_matcher.h"

#include <cmath>
#include <numeric>

namespace cuetrack {

const std::vector<int>& ComponentMatcher::solve(std::size_t nr, std::size_t nc, const std::vector<AssignmentEdge>& edges,
                                              double fill) {
  row_to_col_.assign(nr, -1);
  parent_.resize(nr + nc);
  std::iota(parent_.begin(), parent_.end(), 0);
  for (const AssignmentEdge& e : edges) unite(e.r, int(nr) + e.c);
  // Component id per root, and the rows / columns / edges of each.
  comp_.assign(nr + nc, -1);
  int n_comp = 0;
  for (const AssignmentEdge& e : edges) {
    const int r = find(e.r);
    if (comp_[std::size_t(r)] < 0) comp_[std::size_t(r)] = n_comp++;
  }
  members_.assign(std::size_t(n_comp), {});
  edges_of_.assign(std::size_t(n_comp), {});
  local_.assign(nr + nc, -1);
  auto add_member = [&](int node) {
    if (local_[std::size_t(node)] >= 0) return;
    auto& m = members_[std::size_t(comp_[std::size_t(find(node))])];
    local_[std::size_t(node)] = int(node < int(nr) ? m.rows.size() : m.cols.size());
    (node < int(nr) ? m.rows : m.cols).push_back(node < int(nr) ? node : node - int(nr));
  };
  for (std::size_t k = 0; k < edges.size(); ++k) {
    add_member(edges[k].r);
    add_member(int(nr) + edges[k].c);
    edges_of_[std::size_t(comp_[std::size_t(find(edges[k].r))])].push_back(k);
  }
  for (std::size_t k = 0; k < std::size_t(n_comp); ++k) {
    const auto& m = members_[k];
    if (edges_of_[k].size() == 1) {  // one pair: take it
      const AssignmentEdge& e = edges[edges_of_[k][0]];
      if (std::isfinite(e.cost)) row_to_col_[std::size_t(e.r)] = e.c;
      continue;
    }
    cm_ = CostMatrix(m.rows.size(), m.cols.size(), fill);
    is_edge_.assign(m.rows.size() * m.cols.size(), 0);
    for (std::size_t x : edges_of_[k]) {
      const AssignmentEdge& e = edges[x];
      const std::size_t r = std::size_t(local_[std::size_t(e.r)]), c = std::size_t(local_[nr + std::size_t(e.c)]);
      cm_.at(r, c) = e.cost;
      is_edge_[r * m.cols.size() + c] = 1;
    }
    const auto& a = solver_.solve(cm_);
    // A row given a non-edge (a fill pair) stays unmatched.
    for (std::size_t r = 0; r < m.rows.size(); ++r)
      if (a[r] >= 0 && is_edge_[r * m.cols.size() + std::size_t(a[r])])
        row_to_col_[std::size_t(m.rows[r])] = m.cols[std::size_t(a[r])];
  }
  return row_to_col_;
}

int ComponentMatcher::find(int x) {
  while (parent_[std::size_t(x)] != x) x = parent_[std::size_t(x)] = parent_[std::size_t(parent_[std::size_t(x)])];
  return x;
}

void ComponentMatcher::unite(int a, int b) {
  a = find(a), b = find(b);
  if (a != b) parent_[std::size_t(a)] = b;
}

}  // namespace cuetrack
