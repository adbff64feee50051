// Declarative, validated YAML configs.
//
// A config struct lists its options once, with defaults as member
// initialisers, a help line and an optional check:
//
//   struct FooConfig {
//     double radius = 3.0;
//     std::string mode = "fast";
//     BarConfig bar;
//     template <class V> void visit(V& v) {
//       v("radius", radius, "search radius in metres", config::positive<double>());
//       v("mode", mode, "fast or exact", config::one_of({"fast", "exact"}));
//       v.section("bar", bar, "the bar step");
//     }
//   };
//
// Then config::load<FooConfig>(path) reads YAML strictly (unknown keys,
// wrong types and failed checks are terraseg::Error naming file and key),
// config::to_yaml(cfg) writes every option with its help as a comment, and
// config::validate(cfg, where) re-runs the checks (e.g. after CLI overrides).
// YAML keys mirror the struct fields one to one.
#pragma once
#include <yaml-cpp/yaml.h>

#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "data/core/error.hpp"

namespace terraseg::config {

template <class T>
using Check = std::function<std::string(const T&)>;  // "" when fine, else what is wrong

template <class T>
Check<T> positive() {
  return [](const T& v) { return v > T(0) ? std::string() : std::string("must be > 0"); };
}
template <class T>
Check<T> non_negative() {
  return [](const T& v) { return v >= T(0) ? std::string() : std::string("must be >= 0"); };
}
template <class T>
Check<T> in_range(T lo, T hi) {
  return [lo, hi](const T& v) {
    if (v >= lo && v <= hi) return std::string();
    std::ostringstream s;
    s << "must be in [" << lo << ", " << hi << "]";
    return s.str();
  };
}
Check<std::string> one_of(std::vector<std::string> allowed);
template <class T>
Check<std::vector<T>> each(Check<T> c) {
  return [c](const std::vector<T>& v) {
    for (const auto& x : v) {
      std::string e = c(x);
      if (!e.empty()) return "every entry " + e;
    }
    return std::string();
  };
}

namespace detail {
std::string describe(const YAML::Node& n);
template <class T>
struct TypeName {
  static const char* get() {
    if constexpr (std::is_same_v<T, bool>) return "true or false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else if constexpr (std::is_same_v<T, std::string>) return "a string";
    else return "a list";
  }
};
template <class T>
T convert(const YAML::Node& n, const std::string& where, const std::string& key) {
  try {
    if constexpr (std::is_same_v<T, std::string>) {
      if (!n.IsScalar()) throw YAML::BadConversion(n.Mark());
      return n.Scalar();
    } else if constexpr (std::is_arithmetic_v<T>) {
      if (!n.IsScalar()) throw YAML::BadConversion(n.Mark());
      return n.as<T>();
    } else {
      if (!n.IsSequence()) throw YAML::BadConversion(n.Mark());
      T out;
      for (const auto& e : n) out.push_back(convert<typename T::value_type>(e, where, key));
      return out;
    }
  } catch (const YAML::Exception&) {
    throw Error(where, "option '" + key + "' must be " + TypeName<T>::get() + ", got " + describe(n));
  }
}
template <class T>
void emit_value(std::ostream& os, const T& v) {
  if constexpr (std::is_same_v<T, bool>) os << (v ? "true" : "false");
  else if constexpr (std::is_same_v<T, std::string>) os << '"' << v << '"';
  else if constexpr (std::is_arithmetic_v<T>) os << +v;
  else {
    os << "[";
    for (size_t i = 0; i < v.size(); ++i) {
      if (i) os << ", ";
      emit_value(os, v[i]);
    }
    os << "]";
  }
}
}  // namespace detail

// Reads options from a YAML mapping; throws on unknown keys, wrong types, failed checks.
class Loader {
 public:
  Loader(const YAML::Node& node, std::string where, std::string prefix = "")
      : node_(node), where_(std::move(where)), prefix_(std::move(prefix)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      throw Error(where_, (prefix_.empty() ? std::string("config") : "section '" + prefix_ + "'") +
                              " must be a mapping of key: value, got " + detail::describe(node_));
  }
  template <class T>
  void operator()(const char* key, T& value, const char* /*help*/, Check<T> check = nullptr) {
    known_.insert(key);
    std::string full = prefix_ + key;
    if (node_ && node_.IsMap() && node_[key]) value = detail::convert<T>(node_[key], where_, full);
    if (check) {
      std::string e = check(value);
      if (!e.empty()) throw Error(where_, "option '" + full + "' " + e);
    }
  }
  template <class S>
  void section(const char* key, S& sub, const char* /*help*/) {
    known_.insert(key);
    YAML::Node child = (node_ && node_.IsMap() && node_[key]) ? node_[key] : YAML::Node();
    Loader l(child, where_, prefix_ + key + ".");
    sub.visit(l);
    l.finish();
  }
  void finish() const;

 private:
  YAML::Node node_;
  std::string where_, prefix_;
  std::set<std::string> known_;
};

// Writes every option as YAML with its help line as a comment.
class Dumper {
 public:
  explicit Dumper(std::ostream& os, int indent = 0) : os_(os), indent_(indent) {}
  template <class T>
  void operator()(const char* key, T& value, const char* help, Check<T> = nullptr) {
    os_ << std::string(indent_, ' ') << "# " << help << "\n" << std::string(indent_, ' ') << key << ": ";
    detail::emit_value(os_, value);
    os_ << "\n";
  }
  template <class S>
  void section(const char* key, S& sub, const char* help) {
    os_ << std::string(indent_, ' ') << "# " << help << "\n" << std::string(indent_, ' ') << key << ":\n";
    Dumper d(os_, indent_ + 2);
    sub.visit(d);
  }

 private:
  std::ostream& os_;
  int indent_;
};

// Collects (key, help, default) rows, for --help-config listings.
struct OptionRow {
  std::string key, help, value;
};
class Lister {
 public:
  explicit Lister(std::vector<OptionRow>& rows, std::string prefix = "") : rows_(rows), prefix_(std::move(prefix)) {}
  template <class T>
  void operator()(const char* key, T& value, const char* help, Check<T> = nullptr) {
    std::ostringstream s;
    detail::emit_value(s, value);
    rows_.push_back({prefix_ + key, help, s.str()});
  }
  template <class S>
  void section(const char* key, S& sub, const char*) {
    Lister l(rows_, prefix_ + key + ".");
    sub.visit(l);
  }

 private:
  std::vector<OptionRow>& rows_;
  std::string prefix_;
};

// Applies a YAML node (mapping) onto cfg.
template <class Cfg>
void apply(Cfg& cfg, const YAML::Node& node, const std::string& where) {
  Loader l(node, where);
  cfg.visit(l);
  l.finish();
}

// Loads a YAML file onto the defaults of Cfg (or onto `base`).
YAML::Node load_file(const std::string& path);
template <class Cfg>
Cfg load(const std::string& path, Cfg base = Cfg()) {
  apply(base, load_file(path), path);
  return base;
}

// Parses "a.b.c=value" into a nested YAML mapping (value parsed as YAML).
YAML::Node override_node(const std::string& assignment);

// Re-runs every check on cfg (defaults and overrides).
template <class Cfg>
void validate(Cfg cfg, const std::string& where) {
  apply(cfg, YAML::Node(), where);
}

template <class Cfg>
std::string to_yaml(const Cfg& cfg) {
  std::ostringstream os;
  Cfg copy = cfg;
  Dumper d(os);
  copy.visit(d);
  return os.str();
}

template <class Cfg>
std::vector<OptionRow> list_options(const Cfg& cfg = Cfg()) {
  std::vector<OptionRow> rows;
  Cfg copy = cfg;
  Lister l(rows);
  copy.visit(l);
  return rows;
}

}  // namespace terraseg::config
