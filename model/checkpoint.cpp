#include "model/checkpoint.hpp"

#include "terraseg_git_revision.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"

namespace fs = std::filesystem;

namespace terraseg {
namespace {
std::atomic<unsigned> g_folder_counter{0};

template <class T>
T get(const YAML::Node& n, const char* key, const std::string& path) {
  if (!n[key]) throw Error(path, std::string("checkpoint metadata lacks '") + key + "'");
  try {
    return n[key].as<T>();
  } catch (const YAML::Exception&) {
    throw Error(path, std::string("checkpoint metadata has a bad '") + key + "'");
  }
}
template <class T>
T get_or(const YAML::Node& n, const char* key, T def) {
  if (!n[key]) return def;
  try {
    return n[key].as<T>();
  } catch (const YAML::Exception&) {
    return def;
  }
}
}  // namespace

void write_meta(const CheckpointMeta& m, const std::string& path) {
  std::ostringstream os;
  os << "# terraseg checkpoint: everything inference needs besides ground.pt / split.pt\n";
  os << "format_version: " << m.format_version << "\n";
  os << "ground_net:\n";
  {
    std::string y = config::to_yaml(m.ground_net);
    std::istringstream is(y);
    for (std::string line; std::getline(is, line);) os << "  " << line << "\n";
  }
  os << "split_net:\n";
  {
    std::string y = config::to_yaml(m.split_net);
    std::istringstream is(y);
    for (std::string line; std::getline(is, line);) os << "  " << line << "\n";
  }
  os << "voxel:\n";
  {
    std::string y = config::to_yaml(m.voxel);
    std::istringstream is(y);
    for (std::string line; std::getline(is, line);) os << "  " << line << "\n";
  }
  os << "class_map:\n";
  {
    std::string y = config::to_yaml(m.class_map);
    std::istringstream is(y);
    for (std::string line; std::getline(is, line);) os << "  " << line << "\n";
  }
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "features" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "names" << YAML::Value << YAML::Flow << m.norm.names;
  e << YAML::Key << "mean" << YAML::Value << YAML::Flow << m.norm.mean;
  e << YAML::Key << "std" << YAML::Value << YAML::Flow << m.norm.std;
  e << YAML::EndMap;
  e << YAML::Key << "split_input" << YAML::Value << m.split_input;
  e << YAML::Key << "height_scale" << YAML::Value << m.height_scale;
  e << YAML::Key << "voxel_scales" << YAML::Value << YAML::Flow << m.voxel_scales;
  e << YAML::Key << "stages_trained" << YAML::Value << YAML::Flow << m.stages_trained;
  e << YAML::Key << "data_digest" << YAML::Value << m.data_digest;
  e << YAML::Key << "git_revision" << YAML::Value << m.git_revision;
  e << YAML::Key << "created_utc" << YAML::Value << m.created_utc;
  e << YAML::Key << "command" << YAML::Value << m.command;
  e << YAML::Key << "epoch" << YAML::Value << m.epoch;
  e << YAML::Key << "val_weighted_f1" << YAML::Value << m.val_weighted_f1;
  e << YAML::Key << "val_f1" << YAML::Value << YAML::Flow << m.val_f1;
  e << YAML::Key << "val_iou" << YAML::Value << YAML::Flow << m.val_iou;
  e << YAML::EndMap;
  os << e.c_str() << "\n";
  AtomicFile out(path);
  {
    std::ofstream f(out.temp_path());
    f << os.str();
    if (!f) throw Error(path, "cannot write checkpoint metadata");
  }
  out.commit();
}

CheckpointMeta read_meta(const std::string& path) {
  if (!fs::is_regular_file(path)) throw Error(path, "checkpoint metadata not found (is this a checkpoint folder?)");
  YAML::Node n;
  try {
    n = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw Error(path, std::string("not valid YAML: ") + e.what());
  }
  if (!n.IsMap()) throw Error(path, "checkpoint metadata is not a mapping");
  CheckpointMeta m;
  m.format_version = get<int>(n, "format_version", path);
  if (m.format_version != 1) throw Error(path, "unsupported checkpoint format_version " + std::to_string(m.format_version));
  config::apply(m.ground_net, n["ground_net"], path);
  config::apply(m.split_net, n["split_net"], path);
  config::apply(m.class_map, n["class_map"], path);
  if (!n["voxel"] || !n["voxel"].IsMap()) throw Error(path, "checkpoint metadata lacks 'voxel'");
  config::apply(m.voxel, n["voxel"], path);
  YAML::Node f = n["features"];
  if (!f || !f.IsMap()) throw Error(path, "checkpoint metadata lacks 'features'");
  m.norm.names = get<std::vector<std::string>>(f, "names", path);
  m.norm.mean = get<std::vector<float>>(f, "mean", path);
  m.norm.std = get<std::vector<float>>(f, "std", path);
  if (m.norm.mean.size() != m.norm.names.size() || m.norm.std.size() != m.norm.names.size())
    throw Error(path, "checkpoint feature normalisation does not match its feature list");
  m.split_input = get<std::string>(n, "split_input", path);
  if (m.split_input != "all" && m.split_input != "nonground")
    throw Error(path, "checkpoint split_input must be all or nonground");
  m.height_scale = get<double>(n, "height_scale", path);
  m.voxel_scales = get_or<std::vector<double>>(n, "voxel_scales", {1.0});
  if (m.voxel_scales.empty() || std::any_of(m.voxel_scales.begin(), m.voxel_scales.end(), [](double s) { return !(s > 0); }))
    throw Error(path, "checkpoint voxel_scales must be a non-empty list of positive numbers");
  m.stages_trained = get_or<std::vector<std::string>>(n, "stages_trained", {});
  m.data_digest = get_or<std::string>(n, "data_digest", "unknown");
  m.git_revision = get_or<std::string>(n, "git_revision", "unknown");
  m.created_utc = get_or<std::string>(n, "created_utc", "");
  m.command = get_or<std::string>(n, "command", "");
  m.epoch = get_or<int>(n, "epoch", 0);
  m.val_weighted_f1 = get_or<double>(n, "val_weighted_f1", -1.0);
  m.val_f1 = get_or<std::vector<double>>(n, "val_f1", {});
  m.val_iou = get_or<std::vector<double>>(n, "val_iou", {});
  return m;
}

void write_folder_atomically(const std::string& dir, const std::function<void(const std::string&)>& fill) {
  fs::path final_path(dir);
  fs::path parent = final_path.parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw Error(dir, "output folder does not exist: " + parent.string());
  std::string suffix = std::to_string(::getpid()) + "-" + std::to_string(g_folder_counter++);
  fs::path tmp = final_path.string() + ".tmp-" + suffix;
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  try {
    fill(tmp.string());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  fs::path old = final_path.string() + ".old-" + suffix;
  bool had_old = fs::exists(final_path);
  if (had_old && std::rename(final_path.c_str(), old.c_str()) != 0) {
    fs::remove_all(tmp, ec);
    throw Error(dir, "cannot replace existing checkpoint folder");
  }
  if (std::rename(tmp.c_str(), final_path.c_str()) != 0) {
    if (had_old) std::rename(old.c_str(), final_path.c_str());
    fs::remove_all(tmp, ec);
    throw Error(dir, "cannot write checkpoint folder");
  }
  if (had_old) fs::remove_all(old, ec);
}

std::string git_revision() { return TERRASEG_GIT_REVISION; }

std::string utc_now_iso() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

}  // namespace terraseg
