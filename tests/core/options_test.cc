#include "core/options.h"

#include <gtest/gtest.h>

#include <map>

#include "tests/support/input_error.h"

using namespace cuetrack;

namespace {

struct Inner {
  int n = 3;
  template <class V>
  void visit(V& v) {
    v.field("n", n, closed(1, 10), "a count");
  }
};

struct Outer {
  std::string kind = "a";
  double x = 0.5;
  double floor = -INFINITY;
  bool on = true;
  Inner inner, unused;
  template <class V>
  void visit(V& v) {
    v.field("kind", kind, Choices{{"a", "b"}}, "which");
    v.field("x", x, left_open(0, 1), "a fraction");
    v.field("floor", floor, any_number().or_minus_inf(), "a floor");
    v.field("on", on, "a switch");
    v.section("inner", inner, true, "inner_");
    v.section("unused", unused, kind == "b");
    v.check("x", on || x < 0.9 ? "" : "must be < 0.9 when off");
  }
};

// The message validate_options gives, "" when `o` is valid.
std::string error_of(const Outer& o) {
  const std::string m = cuetrack::testing::message_of([&] { validate_options("top", o); });
  return m == cuetrack::testing::kNoInputError ? "" : m;
}

// Lists key paths and rule texts, as a docs generator would.
struct Lister : OptionVisitor<Lister> {
  std::string path;
  std::map<std::string, std::string>* out;
  using OptionVisitor::field;
  template <class T, class R>
  void field(const char* key, T&, const R& rule, const char*) {
    if constexpr (std::is_same_v<R, Range>) (*out)[path + key] = rule.text();
    else if constexpr (std::is_same_v<R, Choices>) (*out)[path + key] = rule.text("|");
    else (*out)[path + key] = "";
  }
  template <class S>
  void section(const char* key, S& s, bool = true, const char* = nullptr) {
    Lister sub{{}, path + key + ".", out};
    s.visit(sub);
  }
};

}  // namespace

TEST(Options, RangeTextAndMembership) {
  EXPECT_EQ(closed(0, 1).text(), "[0, 1]");
  EXPECT_EQ(left_open(0, 1).text(), "(0, 1]");
  EXPECT_EQ(right_open(0, 1).text(), "[0, 1)");
  EXPECT_EQ(at_least(1).text(), ">= 1");
  EXPECT_EQ(greater_than(0).text(), "> 0");
  EXPECT_EQ(any_number().or_minus_inf().text(), "a finite number or -inf");
  EXPECT_TRUE(left_open(0, 1).contains(1));
  EXPECT_FALSE(left_open(0, 1).contains(0));
  EXPECT_FALSE(right_open(0, 1).contains(1));
  EXPECT_FALSE(at_least(0).contains(NAN));
  EXPECT_FALSE(at_least(0).contains(INFINITY));
  EXPECT_FALSE(any_number().contains(-INFINITY));
  EXPECT_TRUE(any_number().or_minus_inf().contains(-INFINITY));
  EXPECT_FALSE(any_number().or_minus_inf().contains(INFINITY));
}

TEST(Options, DefaultsValidate) { EXPECT_EQ(error_of(Outer{}), ""); }

TEST(Options, ErrorsNameTheKeyPath) {
  Outer o;
  o.x = 0;
  EXPECT_EQ(error_of(o), "top.x: must be in (0, 1], got 0");
  o = {};
  o.kind = "c";
  EXPECT_EQ(error_of(o), "top.kind: unknown 'c' (known: a, b)");
  o = {};
  o.inner.n = 0;
  EXPECT_EQ(error_of(o), "top.inner.n: must be in [1, 10], got 0");
  o = {};
  o.floor = INFINITY;
  EXPECT_EQ(error_of(o), "top.floor: must be a finite number or -inf, got inf");
  o = {};
  o.on = false;
  o.x = 0.95;
  EXPECT_EQ(error_of(o), "top.x: must be < 0.9 when off");
}

TEST(Options, UnusedSectionsAreNotValidated) {
  Outer o;
  o.unused.n = 0;
  EXPECT_EQ(error_of(o), "");
  o.kind = "b";
  EXPECT_EQ(error_of(o), "top.unused.n: must be in [1, 10], got 0");
}

TEST(Options, OneDeclarationListsEveryKey) {
  std::map<std::string, std::string> keys;
  Outer o;
  Lister l{{}, "", &keys};
  o.visit(l);
  EXPECT_EQ(keys, (std::map<std::string, std::string>{{"kind", "a|b"},
                                                      {"x", "(0, 1]"},
                                                      {"floor", "a finite number or -inf"},
                                                      {"on", ""},
                                                      {"inner.n", "[1, 10]"},
                                                      {"unused.n", "[1, 10]"}}));
  EXPECT_EQ(option_keys(o), (std::vector<std::string>{"kind", "x", "floor", "on", "inner.n", "unused.n"}));
}
