// One registry per interface: the implementations a `kind`-like key may name,
// each with what builds it. The options schema takes its allowed names from
// the registry (Choices{registry_names(kKinds)}), and make_*() finds the
// entry there, so validation and construction cannot disagree:
//
//   struct DetectorKind { const char* name; std::unique_ptr<Detector> (*make)(const DetectorConfig&); };
//   const DetectorKind kDetectors[] = {{"file", make_file}, {"builtin", make_builtin}};
//   std::vector<std::string> detector_kinds() { return registry_names(kDetectors); }
//   ... find_entry(kDetectors, cfg.kind, "detector.kind").make(cfg);
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/options.h"

namespace cuetrack {

// The names of a registry (an array of entries with a `name`), in order.
template <class Entry, std::size_t N>
std::vector<std::string> registry_names(const Entry (&entries)[N]) {
  std::vector<std::string> out;
  for (const Entry& e : entries) out.emplace_back(e.name);
  return out;
}

// The entry called `name`; InputError "key: unknown 'x' (known: a, b)" when there is none
// (the validator's wording, for callers that skip validation).
template <class Entry, std::size_t N>
const Entry& find_entry(const Entry (&entries)[N], const std::string& name, const std::string& key) {
  for (const Entry& e : entries)
    if (name == e.name) return e;
  throw InputError(key + ": unknown '" + name + "' (known: " + Choices{registry_names(entries)}.text() + ")");
}

}  // namespace cuetrack
