// Fully connected CRF over points (Kraehenbuehl & Koltun 2011), mean-field
// inference with Gaussian message passing on a permutohedral lattice.
//
//   E(x) = sum_i  -log P_i(x_i)
//        + sum_{i<j} [x_i != x_j] ( w_app * exp(-|p_i-p_j|^2/2 s_pos^2 - |c_i-c_j|^2/2 s_col^2)
//                                 + w_smooth * exp(-|p_i-p_j|^2/2 s_smooth^2) )
//
// p: position in metres, c: colour (0..255 per channel). Without colour the
// appearance kernel is dropped. Messages are Gaussian-weighted averages
// (filter(Q) / filter(1), see PermutohedralLattice::filter_normalized), so
// the weights do not depend on the point density.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg {

struct DenseCrfParams {
  int iterations = 5;
  double w_appearance = 2.0;
  double sigma_pos = 1.5;      // metres (appearance kernel)
  double sigma_colour = 20.0;  // 8-bit colour units
  double w_smooth = 1.0;
  double sigma_smooth = 0.7;   // metres (smoothness kernel)
  double min_prob = 1e-4;      // unary = -log(max(p, min_prob))
};

// Mean-field inference with L labels. prob: n rows of L probabilities (the
// unaries), replaced by the marginals Q. rgb (n entries, 0..255) may be null.
void dense_crf(const std::vector<Eigen::Vector3f>& xyz, const std::array<float, 3>* rgb, int labels,
               std::vector<float>& prob, const DenseCrfParams& p);

// Configuration of the CRF smoothing step (building vs tree on the non-ground points).
struct CrfConfig {
  // On by default: with the shipped checkpoint it adds +0.003 weighted F1 on
  // the held-out real tile (building +0.007, tree +0.004) on top of ground
  // components, and changes nothing measurable on rgb/lidarprod
  // (experiments/RESULTS.md, ## Inference). With the session-1 checkpoint it
  // had lowered the score, so the decision follows the model.
  bool enabled = true;
  int iterations = 5;
  double w_appearance = 2.0;
  double sigma_pos = 1.5;
  double sigma_colour = 20.0;
  double w_smooth = 1.0;
  double sigma_smooth = 0.7;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "run the fully connected CRF smoothing of building/tree labels");
    v("iterations", iterations, "mean-field iterations", config::in_range<int>(1, 100));
    v("w_appearance", w_appearance, "weight of the appearance kernel (position + colour; dropped without RGB)",
      config::non_negative<double>());
    v("sigma_pos", sigma_pos, "metres: position std-dev of the appearance kernel", config::positive<double>());
    v("sigma_colour", sigma_colour, "colour std-dev of the appearance kernel (8-bit units)",
      config::positive<double>());
    v("w_smooth", w_smooth, "weight of the smoothness kernel (position only)", config::non_negative<double>());
    v("sigma_smooth", sigma_smooth, "metres: position std-dev of the smoothness kernel", config::positive<double>());
  }
  DenseCrfParams params() const {
    DenseCrfParams p;
    p.iterations = iterations;
    p.w_appearance = w_appearance;
    p.sigma_pos = sigma_pos;
    p.sigma_colour = sigma_colour;
    p.w_smooth = w_smooth;
    p.sigma_smooth = sigma_smooth;
    return p;
  }
};

}  // namespace terraseg
