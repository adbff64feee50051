// terraseg-bench-synth-annotate [--quick]: the rule-based annotation's failure
// mode on aircraft-style (Bing-like) synthetic scenes, against the same layout
// in uav style (same seed => same buildings and trees).
//
// For each style: terraseg-synth scene (seed 1, 200 m; 120 m with --quick),
// annotation (data/annotate.hpp) with ground from the truth classification and
// default thresholds, then
//   - building precision / recall, tree precision / recall (points);
//   - where the truth-tree points that end up "building" come from: kept as
//     roof (step 7) or grown under a roof (step 6);
//   - "tree sides look like walls": the share of truth-tree points with
//     verticality > 0.5 (features r = 1 m, the annotation's shape step), next
//     to the same share for truth-building points.
// Also times the two synth styles (points/s, same run).
#include <chrono>
#include <cstdio>
#include <string>

#include "data/label/annotate.hpp"
#include "data/geom/features.hpp"
#include "data/core/log.hpp"
#include "data/synth/synth.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  log::set_quiet(true);
  std::printf("| style | points | synth points/s | building P | building R | tree P | tree R | tree->building as roof | "
              "tree->building grown | tree verticality>0.5 | building verticality>0.5 |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (std::string style : {"uav", "aircraft"}) {
    SynthConfig sc;
    sc.style = style;
    sc.seed = 1;
    sc.size_m = quick ? 120 : 200;
    SynthStats st;
    PointCloud c = synthesize_cloud(sc, &st);
    AnnotateConfig ac;
    ac.ground.source = "classification";
    AnnotateResult r = annotate(c, ac);
    auto lut = ClassMap().make_lut();
    int64_t tp_b = 0, pred_b = 0, true_b = 0, tp_t = 0, pred_t = 0, true_t = 0, t_roof = 0, t_grown = 0;
    for (size_t i = 0; i < c.size(); ++i) {
      uint8_t t = lut[c.classification[i]], p = r.cls[i];
      true_b += t == kBuilding, pred_b += p == kBuilding, tp_b += t == kBuilding && p == kBuilding;
      true_t += t == kTree, pred_t += p == kTree, tp_t += t == kTree && p == kTree;
      if (t == kTree && p == kBuilding) {
        t_roof += r.step[i] == kStepRoof;
        t_grown += r.step[i] == kStepGrown;
      }
    }
    FeatureConfig fc;
    fc.radius = 1.0;
    Features f = compute_features(c, fc);
    int64_t tv = 0, tn = 0, bv = 0, bn = 0;
    for (size_t i = 0; i < c.size(); ++i) {
      uint8_t t = lut[c.classification[i]];
      if (!f.valid[i]) continue;
      if (t == kTree) ++tn, tv += f.verticality[i] > 0.5f;
      if (t == kBuilding) ++bn, bv += f.verticality[i] > 0.5f;
    }
    auto ratio = [](int64_t a, int64_t b) { return b ? double(a) / double(b) : 0.0; };
    std::printf("| %s | %zu | %.0f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n", style.c_str(),
                c.size(), double(st.points) / st.seconds, ratio(tp_b, pred_b), ratio(tp_b, true_b),
                ratio(tp_t, pred_t), ratio(tp_t, true_t), ratio(t_roof, true_t), ratio(t_grown, true_t),
                ratio(tv, tn), ratio(bv, bn));
  }
  return 0;
}
