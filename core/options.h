// Options schema: every options struct lists its fields once, beside the code
// that uses them, in a member template `visit`: key, member, allowed values
// and doc line; the default is the member's initializer.
//
//   struct FlowParams {
//     int grid = 10;
//     template <class V> void visit(V& v) {
//       v.field("grid", grid, closed(2, 50), "points per box side");
//     }
//   };
//
// Generic walkers do the rest from that one list: config/config.cc reads YAML
// into it (unknown keys are errors, renamed keys are read with a warning),
// validate_options() checks it with errors naming the key path
// ("tracker.mdp.flow.grid: must be in [2, 50], got 1"), and config_keys() /
// config_schema() list it for docs/config.md and its check.
//
// What a visitor gets from visit():
//   field(key, bool& / std::string& m, doc)
//   field(key, int& / std::size_t& / double& m, Range, doc)  numbers and their range
//   field(key, std::string& m, Choices, doc)      one of a list of names
//   field(key, std::vector<double>& m, ListOf, doc)  a list of n numbers
//   section(key, Sub& s, used = true, old_prefix = nullptr)
//                                                 nested options (Sub has its own visit),
//                                                 validated only when `used`; with old_prefix,
//                                                 the flat spellings of an older release are
//                                                 still read, with a warning: old_prefix + the
//                                                 key path with '_' for '.' (mdp_flow_grid for
//                                                 mdp.flow.grid)
//   check(key, problem)                           a rule across fields: the problem
//                                                 ("" = none), for the validator only
#pragma once

#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace cuetrack {

// The numbers a field accepts. NaN never is; -inf only with or_minus_inf().
struct Range {
  double lo = -INFINITY, hi = INFINITY;
  bool lo_open = false, hi_open = false;
  bool minus_inf = false;  // -inf accepted too (it means "off")

  Range or_minus_inf() const {
    Range r = *this;
    r.minus_inf = true;
    return r;
  }
  bool contains(double v) const {
    if (minus_inf && v == -INFINITY) return true;
    if (!std::isfinite(v)) return false;
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  // "[0, 1]", "(0, 1]", ">= 1", "> 0", "a finite number"; "... or -inf".
  std::string text() const {
    std::string s;
    if (std::isfinite(lo) && std::isfinite(hi))
      s = (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_open ? ")" : "]");
    else if (std::isfinite(lo))
      s = (lo_open ? "> " : ">= ") + num(lo);
    else if (std::isfinite(hi))
      s = (hi_open ? "< " : "<= ") + num(hi);
    else
      s = "a finite number";
    return minus_inf ? s + " or -inf" : s;
  }
  // "in [0, 1]", ">= 1", "a finite number": what "must be ..." says.
  std::string requirement() const { return (std::isfinite(lo) && std::isfinite(hi) ? "in " : "") + text(); }
  static std::string num(double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  }
};

inline Range any_number() { return {}; }
inline Range at_least(double lo) { return {lo, INFINITY, false, false}; }
inline Range greater_than(double lo) { return {lo, INFINITY, true, false}; }
inline Range closed(double lo, double hi) { return {lo, hi, false, false}; }     // [lo, hi]
inline Range left_open(double lo, double hi) { return {lo, hi, true, false}; }   // (lo, hi]
inline Range right_open(double lo, double hi) { return {lo, hi, false, true}; }  // [lo, hi)

// The names a string field accepts (a registry's names, usually).
struct Choices {
  std::vector<std::string> names;
  bool contains(const std::string& v) const {
    for (const auto& n : names)
      if (n == v) return true;
    return false;
  }
  std::string text(const char* sep = ", ") const {
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "" : sep) + n;
    return s;
  }
};

// A list of exactly n numbers.
struct ListOf {
  std::size_t n;
};

struct NoRule {};

// Base of the visitors: fields without a rule, and the calls a visitor may ignore.
template <class Derived>
struct OptionVisitor {
  template <class T>
  void field(const char* key, T& m, const char* doc) {
    static_cast<Derived*>(this)->field(key, m, NoRule{}, doc);
  }
  void check(const char*, const std::string&) {}
};

// Checks every field against its rule; throws InputError naming the key path.
class OptionValidator : public OptionVisitor<OptionValidator> {
 public:
  explicit OptionValidator(std::string path) : path_(std::move(path)) {}
  using OptionVisitor::field;

  template <class T, class R>
  void field(const char* key, const T& m, const R& rule, const char*) {
    if constexpr (std::is_same_v<R, Range>) {
      if (!rule.contains(double(m))) fail(key, "must be " + rule.requirement() + ", got " + Range::num(double(m)));
    } else if constexpr (std::is_same_v<R, Choices>) {
      if (!rule.contains(m)) fail(key, "unknown '" + m + "' (known: " + rule.text() + ")");
    } else if constexpr (std::is_same_v<R, ListOf>) {
      if (m.size() != rule.n) fail(key, "must be a list of " + std::to_string(rule.n) + " numbers");
    }
  }
  template <class S>
  void section(const char* key, S& s, bool used = true, const char* = nullptr) {
    if (!used) return;
    OptionValidator sub(path_ + "." + key);
    s.visit(sub);
  }
  void check(const char* key, const std::string& problem) {
    if (!problem.empty()) fail(key, problem);
  }

 private:
  [[noreturn]] void fail(const char* key, const std::string& why) const {
    throw InputError(path_ + "." + key + ": " + why);
  }
  std::string path_;
};

// Every key path of an options struct, relative to it ("max_lost", "flow.grid"), in declaration order.
class OptionKeys : public OptionVisitor<OptionKeys> {
 public:
  explicit OptionKeys(std::vector<std::string>& out, std::string prefix = "") : out_(out), prefix_(std::move(prefix)) {}
  using OptionVisitor::field;
  template <class T, class R>
  void field(const char* key, T&, const R&, const char*) {
    out_.push_back(prefix_ + key);
  }
  template <class S>
  void section(const char* key, S& s, bool = true, const char* = nullptr) {
    OptionKeys sub(out_, prefix_ + key + ".");
    s.visit(sub);
  }

 private:
  std::vector<std::string>& out_;
  std::string prefix_;
};

template <class S>
std::vector<std::string> option_keys(const S& options) {
  std::vector<std::string> out;
  OptionKeys v(out);
  const_cast<S&>(options).visit(v);  // only reads
  return out;
}

// Throws InputError naming the first bad key below `path` ("tracker.baseline.max_age: must be >= 1, got 0").
template <class S>
void validate_options(const std::string& path, const S& options) {
  OptionValidator v(path);
  const_cast<S&>(options).visit(v);  // the validator only reads
}

}  // namespace cuetrack
