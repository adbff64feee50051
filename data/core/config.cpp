#include "data/core/config.hpp"

#include <filesystem>

namespace terraseg::config {

Check<std::string> one_of(std::vector<std::string> allowed) {
  return [allowed](const std::string& v) {
    for (const auto& a : allowed)
      if (a == v) return std::string();
    std::string s = "must be one of:";
    for (const auto& a : allowed) s += " " + a;
    return s + " (got '" + v + "')";
  };
}

namespace detail {
std::string describe(const YAML::Node& n) {
  if (!n || n.IsNull()) return "nothing";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "an unreadable value";
}
}  // namespace detail

void Loader::finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    std::string k = kv.first.as<std::string>();
    if (!known_.count(k)) {
      std::string known;
      for (const auto& x : known_) known += (known.empty() ? "" : ", ") + x;
      throw Error(where_, "unknown option '" + prefix_ + k + "' (known here: " + known + ")");
    }
  }
}

YAML::Node load_file(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw Error(path, "config file not found");
  try {
    YAML::Node n = YAML::LoadFile(path);
    return n;
  } catch (const YAML::Exception& e) {
    throw Error(path, "invalid YAML at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

YAML::Node override_node(const std::string& a) {
  auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0) throw Error("--set", "expected key=value, got '" + a + "'");
  std::string key = a.substr(0, eq), value = a.substr(eq + 1);
  YAML::Node v;
  try {
    v = YAML::Load(value);
  } catch (const YAML::Exception&) {
    v = YAML::Node(value);
  }
  // Build nested maps from the dotted key, innermost first.
  std::vector<std::string> parts;
  size_t s = 0;
  while (true) {
    auto d = key.find('.', s);
    parts.push_back(key.substr(s, d == std::string::npos ? std::string::npos : d - s));
    if (d == std::string::npos) break;
    s = d + 1;
  }
  YAML::Node node = v;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node m(YAML::NodeType::Map);
    m[*it] = node;
    node = m;
  }
  return node;
}

}  // namespace terraseg::config
