#include "pipeline/association/tracker.h"

#include "core/error.h"
#include "pipeline/association/baseline_tracker.h"
#include "pipeline/association/mdp_tracker.h"

namespace cuetrack {
namespace {

// The registries: validation lists their names, make_* builds from them.
struct LifecycleKind {
  const char* name;
  std::unique_ptr<Tracker> (*make)(const TrackerConfig&, std::unique_ptr<Similarity>);
};
const LifecycleKind kLifecycles[] = {
    {"baseline", [](const TrackerConfig& c, std::unique_ptr<Similarity> s) -> std::unique_ptr<Tracker> {
       return std::make_unique<BaselineTracker>(c, std::move(s));
     }},
    {"mdp", [](const TrackerConfig& c, std::unique_ptr<Similarity> s) -> std::unique_ptr<Tracker> {
       return std::make_unique<MdpTracker>(c, std::move(s));
     }},
};

struct SimilarityKind {
  const char* name;
  std::unique_ptr<Similarity> (*make)(const TrackerConfig&);
};
const SimilarityKind kSimilarities[] = {
    {"handcrafted", [](const TrackerConfig& c) -> std::unique_ptr<Similarity> {
       return std::make_unique<HandcraftedSimilarity>(c.handcrafted);
     }},
    {"learned", [](const TrackerConfig& c) -> std::unique_ptr<Similarity> {
       return std::make_unique<LearnedSimilarity>(c.learned, c.handcrafted);
     }},
};

template <class Kind, std::size_t N>
std::vector<std::string> names(const Kind (&kinds)[N]) {
  std::vector<std::string> out;
  for (const Kind& k : kinds) out.emplace_back(k.name);
  return out;
}

template <class Kind, std::size_t N>
const Kind& find(const Kind (&kinds)[N], const std::string& name, const char* key) {
  for (const Kind& k : kinds)
    if (name == k.name) return k;
  throw InputError(std::string("tracker.") + key + ": unknown '" + name + "' (known: " +
                   Choices{names(kinds)}.text() + ")");
}

}  // namespace

std::vector<std::string> tracker_lifecycles() { return names(kLifecycles); }
std::vector<std::string> tracker_similarities() { return names(kSimilarities); }

Tracker::~Tracker() = default;

void validate(const TrackerConfig& c) { validate_options("tracker", c); }

std::unique_ptr<Similarity> make_similarity(const TrackerConfig& c) {
  return find(kSimilarities, c.similarity, "similarity").make(c);
}

std::unique_ptr<Tracker> make_tracker(const TrackerConfig& c) {
  validate(c);
  return find(kLifecycles, c.lifecycle, "lifecycle").make(c, make_similarity(c));
}

}  // namespace cuetrack
