#include "pipeline/association/tracker.h"

#include "core/error.h"
#include "core/registry.h"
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

}  // namespace

std::vector<std::string> tracker_lifecycles() { return registry_names(kLifecycles); }
std::vector<std::string> tracker_similarities() { return registry_names(kSimilarities); }

Tracker::~Tracker() = default;

void validate(const TrackerConfig& c) { validate_options("tracker", c); }

std::unique_ptr<Similarity> make_similarity(const TrackerConfig& c) {
  return find_entry(kSimilarities, c.similarity, "tracker.similarity").make(c);
}

std::unique_ptr<Tracker> make_tracker(const TrackerConfig& c) {
  validate(c);
  return find_entry(kLifecycles, c.lifecycle, "tracker.lifecycle").make(c, make_similarity(c));
}

}  // namespace cuetrack
