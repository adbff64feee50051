// terraseg-fuse-mesh --uav-mesh U --city-mesh C --output FUSED.(obj|ply|glb|gltf)
//   [--uav-points U.las --city-points C.las] [--uav-out U2.obj] [--report R.json]
// Registers a UAV mesh onto a city mesh (both sampled to points, ground from
// the cloth-simulation filter or from labelled clouds, then the terraseg-fuse
// pipeline), moves every UAV vertex by the final transform and the non-rigid
// seam field, clips city faces to the outside of the UAV footprint and writes
// the fused mesh (PLY: face properties "source", 0 city / 1 UAV, and "class",
// ASPRS; OBJ: groups city / uav; glTF/GLB: meshes "city" / "uav", one
// primitive per class, vertex attributes _SOURCE and _CLASS and primitive
// extras {"source", "class"}) and a JSON report with the fused mesh's seam-gap statistics.
#include <chrono>
#include <cstdio>
#include <fstream>

#include "data/core/output_paths.hpp"
#include "data/core/atomic_file.hpp"
#include "data/cli/cli_util.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_gltf_write.hpp"
#include "fusion/mesh_fusion.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  CLI::App app{"terraseg-fuse-mesh: fuse a UAV mesh into a city mesh (configs/fuse-mesh.yaml lists every option)",
               "terraseg-fuse-mesh"};
  cli::CommonOptions common;
  cli::add_common(app, common);
  std::string uav, city, output, uav_pts, city_pts, uav_out, report;
  app.add_option("--uav-mesh", uav, "UAV mesh (OBJ, PLY, glTF/GLB, b3dm, tileset.json)")->required();
  app.add_option("--city-mesh", city, "city mesh (same formats); its CRS is the target CRS")->required();
  app.add_option("--output,-o", output, "fused mesh (.obj, .ply, .glb or .gltf)")->required();
  app.add_option("--uav-points", uav_pts, "labelled UAV cloud for the registration (ASPRS ground class)");
  app.add_option("--city-points", city_pts, "labelled city cloud for the registration");
  app.add_option("--uav-out", uav_out, "the corrected UAV mesh alone (.obj, .ply, .glb or .gltf)");
  app.add_option("--report", report, "JSON report (mesh counts, seam gap of the fused mesh, registration stages)");
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-fuse-mesh", [&]() -> int {
    fusion::MeshFuseConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    check_outputs({uav, city, uav_pts, city_pts}, {output, uav_out, report});
    auto ext_of = [](const std::string& p) {
      const size_t dot = p.find_last_of('.');
      std::string e = dot == std::string::npos ? std::string() : p.substr(dot);
      for (auto& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
      return e;
    };
    auto ext_ok = [&](const std::string& p, const char* what) {
      if (p.empty()) return;
      const std::string e = ext_of(p);
      if (e != ".obj" && e != ".ply" && e != ".glb" && e != ".gltf")
        throw Error(p, std::string(what) + " must end in .obj, .ply, .glb or .gltf");
    };
    ext_ok(output, "--output");
    ext_ok(uav_out, "--uav-out");
    if (uav_pts.empty() != city_pts.empty())
      throw Error("terraseg-fuse-mesh", "--uav-points and --city-points go together");
    const auto t0 = std::chrono::steady_clock::now();
    Mesh um = read_mesh(uav, cfg.sample.read_options());
    Mesh cm = read_mesh(city, cfg.sample.read_options());
    PointCloud up, cp;
    if (!uav_pts.empty()) {
      up = read_cloud(uav_pts);
      cp = read_cloud(city_pts);
      cfg.ground_from = "points";
    }
    fusion::MeshFusion f = fusion::fuse_meshes(um, cm, cfg, uav_pts.empty() ? nullptr : &up,
                                               city_pts.empty() ? nullptr : &cp, uav, city);
    const std::string oe = ext_of(output);
    if (oe == ".ply") {
      write_mesh_ply(f.fused, output, {FaceProperty{"source", f.face_source}, FaceProperty{"class", f.face_class}});
    } else if (oe == ".glb" || oe == ".gltf") {
      Mesh g = f.fused;
      g.groups = {"city", "uav"};
      g.face_group = f.face_source;
      g.face_properties = {FaceProperty{"source", f.face_source}, FaceProperty{"class", f.face_class}};
      write_mesh_gltf(g, output);
    } else {
      ObjWriteOptions o;
      o.face_group = &f.face_source;
      o.group_names = {"city", "uav"};
      write_mesh_obj(f.fused, output, o);
    }
    if (!uav_out.empty()) {
      const std::string ue = ext_of(uav_out);
      if (ue == ".ply")
        write_mesh_ply(f.uav_corrected, uav_out);
      else if (ue == ".glb" || ue == ".gltf")
        write_mesh_gltf(f.uav_corrected, uav_out);
      else
        write_mesh_obj(f.uav_corrected, uav_out);
    }
    if (!report.empty()) {
      AtomicFile a(report);
      {
        std::ofstream o(a.temp_path());
        o << fusion::mesh_fusion_report_json(f, uav, city, output);
        if (!o) throw Error(report, "write failed");
      }
      a.commit();
    }
    const auto& s = f.stats;
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("city faces %zu: kept %zu, clipped %zu (-> %zu pieces), removed %zu; city vertices inside footprint: %zu\n",
                s.city_faces, s.city_kept, s.city_clipped, s.city_pieces, s.city_removed, s.max_inside_vertices);
    std::printf("uav faces %zu, fused faces %zu, footprint %.1f m2\n", s.uav_faces, s.fused_faces, s.footprint_area);
    if (s.mesh_seam.valid())
      std::printf("mesh seam gap (UAV ground vs city ground, border band %.1f m): mean %.3f median %.3f p95 %.3f max %.3f m (%zu cells)\n",
                  cfg.fuse.border.band_width, s.mesh_seam.mean, s.mesh_seam.median, s.mesh_seam.p95, s.mesh_seam.max,
                  s.mesh_seam.cells);
    else
      std::printf("mesh seam gap: no border ground overlap\n");
    if (s.seam_step.valid())
      std::printf("fused-mesh step along the footprint edge: mean %.3f median %.3f p95 %.3f max %.3f m (%zu samples)\n",
                  s.seam_step.mean, s.seam_step.median, s.seam_step.p95, s.seam_step.max, s.seam_step.cells);
    if (s.seam_step_ground.valid())
      std::printf("  of which on the ground: mean %.3f median %.3f p95 %.3f max %.3f m (%zu samples)\n",
                  s.seam_step_ground.mean, s.seam_step_ground.median, s.seam_step_ground.p95, s.seam_step_ground.max,
                  s.seam_step_ground.cells);
    std::printf("%.2f s -> %s\n", sec, output.c_str());
    return 0;
  });
}
