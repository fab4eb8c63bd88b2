#include "config/config.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "core/file_check.h"

namespace cuetrack {
namespace {

// What one parse shares: the file name errors start with, the warnings, and
// the line of every key given (validation errors name it).
struct ParseContext {
  std::string file;
  std::vector<std::string> warnings;
  std::map<std::string, int> lines;  // key path -> 1-based line

  std::string where(const std::string& path) const {
    const auto it = lines.find(path);
    return it == lines.end() ? file : file + ":" + std::to_string(it->second);
  }
};

int line_of(const YAML::Node& n) { return n && n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

// Reads one mapping of the YAML tree. Every key read is remembered, so that
// done() can reject the keys nobody asked for (typos).
class Section {
 public:
  Section(const YAML::Node& node, std::string path, ParseContext& ctx)
      : node_(node), path_(std::move(path)), ctx_(ctx) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) fail("", "must be a mapping of keys to values");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    const std::string where = key.empty() ? path_ : join(path_, key);
    throw InputError(ctx_.where(where) + ": " + (where.empty() ? "" : where + ": ") + why);
  }

  template <class T>
  void get(const std::string& key, T& out) {
    const YAML::Node v = given(key);
    if (!v) return;
    if (!v.IsScalar()) fail(key, "must be a single value");
    try {
      if constexpr (std::is_same_v<T, bool>) {
        out = v.as<bool>();
      } else if constexpr (std::is_integral_v<T>) {
        // Read as double first so "2.5" is an error, not 2.
        const double d = v.as<double>();
        if (d != std::floor(d) || std::fabs(d) > 2e9) fail(key, "must be an integer, got '" + v.Scalar() + "'");
        if (std::is_unsigned_v<T> && d < 0) fail(key, "must be >= 0, got '" + v.Scalar() + "'");
        out = T(d);
      } else if constexpr (std::is_floating_point_v<T>) {
        const std::string& s = v.Scalar();
        if (s == "-inf" || s == "-.inf") out = -INFINITY;
        else if (s == "inf" || s == ".inf") out = INFINITY;
        else out = v.as<T>();
      } else {
        out = v.as<std::string>();
      }
    } catch (const YAML::Exception&) {
      const char* want = std::is_same_v<T, bool> ? "true or false" : std::is_arithmetic_v<T> ? "a number" : "a string";
      fail(key, std::string("must be ") + want + ", got '" + v.Scalar() + "'");
    }
  }

  void ignore(const std::string& key) { seen_.insert(key); }

  // A list of numbers, e.g. `mean: [0.485, 0.456, 0.406]`.
  void get_list(const std::string& key, std::vector<double>& out, std::size_t size) {
    const YAML::Node v = given(key);
    if (!v) return;
    if (!v.IsSequence() || v.size() != size) fail(key, "must be a list of " + std::to_string(size) + " numbers");
    std::vector<double> vals;
    for (const auto& e : v) {
      try {
        vals.push_back(e.as<double>());
      } catch (const YAML::Exception&) {
        fail(key, "must be a list of " + std::to_string(size) + " numbers, got '" + (e.IsScalar() ? e.Scalar() : "?") + "'");
      }
    }
    out = std::move(vals);
  }

  Section child(const std::string& key) {
    seen_.insert(key);
    const YAML::Node v = node_ && node_.IsMap() ? static_cast<const YAML::Node&>(node_)[key] : YAML::Node();
    if (const int line = line_of(v)) ctx_.lines[join(path_, key)] = line;
    return Section(v, join(path_, key), ctx_);
  }

  // The old spelling `old_key` of `new_key` (a path below this section, "learned.fps"): its value
  // moves to the new place in the tree, with a warning naming the line; both given is an error.
  void rename(const std::string& old_key, const std::string& new_key) {
    if (!node_ || !node_.IsMap()) return;
    // Const lookups: a non-const operator[] would add the key it looks for.
    auto at = [](const YAML::Node& map, const std::string& k) { return map[k]; };
    const YAML::Node v = at(node_, old_key);
    if (!v) return;
    const std::string new_path = join(path_, new_key);
    YAML::Node parent;
    parent.reset(node_);
    std::string rest = new_key;
    for (auto dot = rest.find('.'); dot != std::string::npos; dot = rest.find('.')) {
      const std::string part = rest.substr(0, dot);
      rest = rest.substr(dot + 1);
      const YAML::Node next = at(parent, part);
      if (!next || next.IsNull()) parent[part] = YAML::Node(YAML::NodeType::Map);
      else if (!next.IsMap()) fail(old_key, "is the old name of " + new_path + ", but " + part + " is not a mapping");
      parent.reset(at(parent, part));
    }
    const YAML::Node given = at(parent, rest);
    if (given && !given.IsNull()) fail(old_key, "is the old name of " + new_path + ", which is given too: keep one");
    parent[rest] = v;
    ctx_.warnings.push_back(ctx_.file + ":" + std::to_string(v.Mark().line + 1) + ": " + join(path_, old_key) +
                            " is deprecated and read as " + new_path + "; rename it");
    node_.remove(old_key);
  }

  void done() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      // A list or mapping as a key ("[a]: 1", "? {x: 1}") is valid YAML but
      // names nothing; as<std::string>() would throw a yaml-cpp exception.
      if (!kv.first.IsScalar())
        throw InputError(ctx_.file + ":" + std::to_string(line_of(kv.first)) + ": " + (path_.empty() ? "" : path_ + ": ") +
                         "a key must be a plain name, not a list or mapping");
      const std::string k = kv.first.as<std::string>();
      if (!seen_.count(k)) {
        ctx_.lines[join(path_, k)] = line_of(kv.first);
        fail(k, "unknown key");
      }
    }
  }

 private:
  // The value given for `key` (remembered as read, its line kept), or an invalid node when none is.
  YAML::Node given(const std::string& key) {
    seen_.insert(key);
    if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node v = static_cast<const YAML::Node&>(node_)[key];
    if (!v || v.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
    if (const int line = line_of(v)) ctx_.lines[join(path_, key)] = line;
    return v;
  }

  YAML::Node node_;
  std::string path_;
  ParseContext& ctx_;
  std::set<std::string> seen_;
};

// The generic walker: reads a section into any options struct through its visit().
class YamlReader : public OptionVisitor<YamlReader> {
 public:
  explicit YamlReader(Section& s) : s_(s) {}
  using OptionVisitor::field;

  template <class T, class R>
  void field(const char* key, T& m, const R& rule, const char*) {
    if constexpr (std::is_same_v<R, ListOf>) s_.get_list(key, m, rule.n);
    else s_.get(key, m);
  }
  template <class S>
  void section(const char* key, S& sub, bool = true, const char* old_prefix = nullptr) {
    if (old_prefix) {
      for (const std::string& k : option_keys(sub)) {
        std::string old = old_prefix + k;
        std::replace(old.begin(), old.end(), '.', '_');
        s_.rename(old, std::string(key) + "." + k);
      }
    }
    read_options(s_.child(key), sub);
  }

  template <class S>
  static void read_options(Section s, S& options) {
    YamlReader r(s);
    options.visit(r);
    s.done();
  }

 private:
  Section& s_;
};

template <class S>
void read_options(Section s, S& options) {
  YamlReader::read_options(std::move(s), options);
}

// `feeds:` is a list; each entry starts from the top-level sections and
// overrides what it names. Names must be unique: they label the stream,
// metrics and topics.
void read_feeds(const YAML::Node& list, ParseContext& ctx, Config& cfg) {
  if (!list || list.IsNull()) return;
  if (!list.IsSequence()) throw InputError(ctx.file + ": feeds: must be a list of feeds");
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string path = "feeds[" + std::to_string(i) + "]";
    Section f(list[i], path, ctx);
    FeedConfig fc = cfg.top_feed();
    fc.source.name.clear();
    read_options(f, fc);
    if (fc.source.uri.empty()) f.fail("source.uri", "required for every feed");
    if (fc.source.name.empty()) f.fail("source.name", "required for every feed (it labels the stream)");
    if (!names.insert(fc.source.name).second) f.fail("source.name", "duplicate feed name '" + fc.source.name + "'");
    cfg.feeds.push_back(std::move(fc));
  }
}

}  // namespace

namespace {
std::string resolve_model_path(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty() || path == "none" || fs::path(path).is_absolute()) return path;
  std::error_code ec;
  if (fs::exists(path, ec)) return path;
  std::vector<fs::path> roots;
  if (const char* env = std::getenv("CUETRACK_MODELS_DIR")) roots.push_back(fs::path(env).parent_path());
  roots.push_back(CUETRACK_INSTALL_DATA_DIR);
  roots.push_back(CUETRACK_SOURCE_DIR);
  for (const auto& r : roots)
    if (fs::exists(r / path, ec)) return (r / path).string();
  return path;  // the stage reports it missing, naming the path as configured
}
}  // namespace

void resolve_model_paths(FeedConfig& cfg) {
  cfg.features.model = resolve_model_path(cfg.features.model);
  LearnedParams& l = cfg.tracker.learned;
  l.model = resolve_model_path(l.model);
  l.model_dir = resolve_model_path(l.model_dir);
  l.model_no_appearance = resolve_model_path(l.model_no_appearance);
  cfg.detector.policy_dir = resolve_model_path(cfg.detector.policy_dir);
  if (cfg.detector.family.find('/') != std::string::npos || cfg.detector.family.ends_with(".json"))
    cfg.detector.family = resolve_model_path(cfg.detector.family);
}

namespace {

void check_file(const char* key, const std::string& path, FileKind kind) {
  const std::string problem = file_problem(path, kind);
  if (!problem.empty()) throw InputError(std::string(key) + ": " + problem);
}

// The files the feed's stages will load, each checked without loading it.
void check_feed_files(const FeedConfig& cfg) {
  if (cfg.features.kind == "cnn") check_file("features.model", cfg.features.model, FileKind::onnx);
  if (cfg.tracker.similarity == "learned") {
    // The model, or the one named after the cues in model_dir.
    const LearnedParams& l = cfg.tracker.learned;
    check_file(l.model.empty() ? "tracker.learned.model_dir" : "tracker.learned.model", learned_model_path(l),
               FileKind::ctw);
  }
  if (cfg.detector.kind == "darknet") {
    check_file("detector.darknet.cfg", cfg.detector.darknet.cfg, FileKind::bytes);
    check_file("detector.darknet.weights", cfg.detector.darknet.weights, FileKind::bytes);
  }
}

}  // namespace

void validate_feed(const FeedConfig& cfg) {
  validate(cfg.detector);
  validate(cfg.features);
  validate(cfg.tracker);
  validate(cfg.pipeline);
  validate(cfg.source);
  check_feed_files(cfg);
}

void validate_config(const Config& cfg) {
  validate_feed(cfg.top_feed());
  for (std::size_t i = 0; i < cfg.feeds.size(); ++i) {
    try {
      validate_feed(cfg.feeds[i]);
    } catch (const InputError& e) {
      throw InputError("feeds[" + std::to_string(i) + "]." + e.what());
    }
  }
  validate_options("log", cfg.log);
  validate_options("state", cfg.state);
  validate(cfg.server);
  validate(cfg.http);
  validate(cfg.mqtt);
}

std::vector<FeedConfig> Config::all_feeds() const {
  return feeds.empty() ? std::vector<FeedConfig>{top_feed()} : feeds;
}

Config default_product_config() {
  // The best row of docs/accuracy.md: the MDP with the hand-crafted similarity measured above the full
  // model (features.kind cnn, similarity learned) with the committed models.
  // Its MDP thresholds are the ones bench/tune_tracker.py chose for it on the training sequences.
  return parse_config("features:\n  kind: histogram\ntracker:\n  lifecycle: mdp\n  similarity: handcrafted\n"
                      "  mdp:\n    search_widths: 2\n    ambiguity_weight: 0\n    track_min_iou: 0.3\n"
                      "    camera_motion_min_targets: 3\n",
                      "built-in defaults");
}

Config parse_config(const std::string& yaml, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw InputError(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  Config cfg;
  ParseContext ctx{name, {}, {}};
  {
    Section top(root, "", ctx);
    top.ignore("feeds");
    read_options(top, cfg);
  }
  read_feeds(root.IsMap() ? static_cast<const YAML::Node&>(root)["feeds"] : YAML::Node(), ctx, cfg);
  {
    resolve_model_paths(cfg);  // the top-level sections
    for (auto& f : cfg.feeds) resolve_model_paths(f);
  }
  try {
    validate_config(cfg);
  } catch (const InputError& e) {
    // "feeds[1].tracker.mdp.max_lost: ..." is at that key's line, or at the top-level key the feed inherited.
    const std::string what = e.what();
    std::string key = what.substr(0, what.find(": "));
    if (!ctx.lines.count(key) && key.rfind("feeds[", 0) == 0) key = key.substr(key.find("].") + 2);
    throw InputError(ctx.where(key) + ": " + what);
  }
  cfg.warnings = std::move(ctx.warnings);
  return cfg;
}

namespace {

// Lists an options struct: key paths, defaults (of a default-constructed struct), rules and docs.
class SchemaLister : public OptionVisitor<SchemaLister> {
 public:
  SchemaLister(std::string path, std::vector<ConfigKey>& keys, std::vector<std::pair<std::string, std::string>>& renamed)
      : path_(std::move(path)), keys_(keys), renamed_(renamed) {}
  using OptionVisitor::field;

  template <class T, class R>
  void field(const char* key, const T& m, const R& rule, const char* doc) {
    ConfigKey k{join(path_, key), value_text(m), "", doc};
    if constexpr (std::is_same_v<R, Range>) k.allowed = rule.requirement();
    else if constexpr (std::is_same_v<R, Choices>) k.allowed = "one of: " + rule.text();
    else if constexpr (std::is_same_v<R, ListOf>) k.allowed = std::to_string(rule.n) + " numbers";
    keys_.push_back(std::move(k));
  }
  template <class S>
  void section(const char* key, S& sub, bool = true, const char* old_prefix = nullptr) {
    const std::string path = join(path_, key);
    if (old_prefix) {
      for (const std::string& k : option_keys(sub)) {
        std::string old = old_prefix + k;
        std::replace(old.begin(), old.end(), '.', '_');
        renamed_.emplace_back(join(path_, old), path + "." + k);
      }
    }
    SchemaLister inner(path, keys_, renamed_);
    sub.visit(inner);
  }

 private:
  template <class T>
  static std::string value_text(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      return v ? "true" : "false";
    } else if constexpr (std::is_integral_v<T>) {
      return std::to_string(v);
    } else if constexpr (std::is_floating_point_v<T>) {
      return std::isinf(v) ? (v < 0 ? "-inf" : "inf") : Range::num(v);
    } else if constexpr (std::is_same_v<T, std::string>) {
      return v.empty() ? "\"\"" : v;
    } else {
      std::string s;
      for (double x : v) s += (s.empty() ? "" : ", ") + value_text(x);
      return "[" + s + "]";
    }
  }

  std::string path_;
  std::vector<ConfigKey>& keys_;
  std::vector<std::pair<std::string, std::string>>& renamed_;
};

}  // namespace

namespace {
struct Schema {
  std::vector<ConfigKey> keys;
  std::vector<std::pair<std::string, std::string>> renamed;
};
Schema list_schema() {
  Schema s;
  Config defaults;
  SchemaLister l("", s.keys, s.renamed);
  defaults.visit(l);
  return s;
}
}  // namespace

std::vector<ConfigKey> config_schema() { return list_schema().keys; }

std::string config_key_row(const ConfigKey& k) {
  std::string doc = k.doc;
  for (std::size_t i = doc.find('|'); i != std::string::npos; i = doc.find('|', i + 2)) doc.replace(i, 1, "\\|");
  return "| `" + k.key + "` | `" + k.default_value + "` | " + doc + (k.allowed.empty() ? "" : ", " + k.allowed) + " |";
}
std::vector<std::pair<std::string, std::string>> config_renamed_keys() { return list_schema().renamed; }

std::vector<std::string> config_keys() { return option_keys(Config{}); }

Config load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path);
}

}  // namespace cuetrack
