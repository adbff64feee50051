#include "data/cli/cli_util.hpp"

#include <cstdio>
#include <exception>
#include <new>

#include "data/io/io.hpp"

namespace terraseg::cli {

int run(const char* prog, const std::function<int()>& body) {
  try {
    return body();
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: %s\n", prog, e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: out of memory\n", prog);
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", prog, e.what());
    return 1;
  }
}

void add_common(CLI::App& app, CommonOptions& o) {
  app.add_option("--config", o.config_path, "YAML config (see --help-config for every option)");
  app.add_option("--set", o.sets, "override one config option: key.sub=value (repeatable)");
  app.add_flag("--quiet,-q", o.quiet, "no progress or log lines on stderr");
  app.add_flag("--help-config", o.help_config, "print every config option with its default and help, then exit");
  // Mesh inputs (OBJ, PLY with faces, glTF/GLB, b3dm, tileset.json) are sampled to points by
  // read_cloud/open_reader in the binaries that enable them (enable_mesh_inputs()); this
  // YAML (configs/mesh.yaml, MeshSampleConfig) sets how.
  if (auto load = mesh_input_handlers().load_config)
    app.add_option_function<std::string>(
        "--mesh-config", [load](const std::string& path) { load(path); },
        "YAML of mesh sampling options for mesh inputs (see configs/mesh.yaml)");
}

int parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s (see --help)\n", app.get_name().c_str(), e.what());
    return 2;
  } catch (const Error& e) {  // an option callback (e.g. --mesh-config) failed
    std::fprintf(stderr, "%s: %s\n", app.get_name().c_str(), e.what());
    return 1;
  }
  return -1;
}

}  // namespace terraseg::cli
