#include "core/registry.h"

#include <gtest/gtest.h>

#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;
using cuetrack::testing::kNoInputError;

namespace {

struct Kind {
  const char* name;
  int (*make)(int);
};
const Kind kKinds[] = {
    {"double", [](int x) { return 2 * x; }},
    {"square", [](int x) { return x * x; }},
};

struct Options {
  std::string kind = "double";
  template <class V>
  void visit(V& v) {
    v.field("kind", kind, Choices{registry_names(kKinds)}, "which");
  }
};

}  // namespace

TEST(Registry, NamesInOrderAndEntriesByName) {
  EXPECT_EQ(registry_names(kKinds), (std::vector<std::string>{"double", "square"}));
  EXPECT_EQ(find_entry(kKinds, "square", "x.kind").make(3), 9);
  EXPECT_EQ(message_of([] { find_entry(kKinds, "cube", "x.kind"); }), "x.kind: unknown 'cube' (known: double, square)");
}

// The schema's Choices and find_entry read the same list: what validates is what builds, with the same message.
TEST(Registry, TheSchemaAcceptsWhatBuilds) {
  Options o;
  for (const std::string& name : registry_names(kKinds)) {
    o.kind = name;
    EXPECT_EQ(message_of([&] { validate_options("x", o); }), kNoInputError);
    EXPECT_STREQ(find_entry(kKinds, o.kind, "x.kind").name, name.c_str());
  }
  o.kind = "cube";
  EXPECT_EQ(message_of([&] { validate_options("x", o); }), message_of([&] { find_entry(kKinds, o.kind, "x.kind"); }));
}
