#include "infer/crf.hpp"

#include <algorithm>
#include <cmath>

#include "data/core/error.hpp"
#include "infer/permutohedral.hpp"

namespace terraseg {

namespace {
// Builds a lattice over position (/sigma_pos) and optionally colour (/sigma_colour).
void build_lattice(PermutohedralLattice& lat, const std::vector<Eigen::Vector3f>& xyz,
                   const std::array<float, 3>* rgb, double sigma_pos, double sigma_colour) {
  const size_t n = xyz.size();
  const int d = rgb ? 6 : 3;
  std::vector<float> f(n * d);
  Eigen::Vector3f mn = Eigen::Vector3f::Constant(1e30f);
  for (const auto& p : xyz) mn = mn.cwiseMin(p);  // translation-invariant: keep lattice keys small
  const float ip = 1.0f / static_cast<float>(sigma_pos), ic = 1.0f / static_cast<float>(sigma_colour);
  for (size_t i = 0; i < n; ++i) {
    float* r = &f[i * d];
    for (int k = 0; k < 3; ++k) r[k] = (xyz[i][k] - mn[k]) * ip;
    if (rgb)
      for (int k = 0; k < 3; ++k) r[3 + k] = rgb[i][k] * ic;
  }
  lat.init(f.data(), d, n);
}
}  // namespace

void dense_crf(const std::vector<Eigen::Vector3f>& xyz, const std::array<float, 3>* rgb, int L,
               std::vector<float>& prob, const DenseCrfParams& p) {
  const size_t n = xyz.size();
  if (n == 0 || L < 2) return;
  if (L > 16) throw Error("dense crf", "at most 16 labels");
  if (prob.size() != n * size_t(L)) throw Error("dense crf", "probabilities do not match the points");
  std::vector<float> unary(n * L);
  for (size_t i = 0; i < n * L; ++i)
    unary[i] = -std::log(std::max(prob[i], static_cast<float>(p.min_prob)));
  const bool use_app = p.w_appearance > 0;
  const bool use_smooth = p.w_smooth > 0;
  PermutohedralLattice app, smooth;
  // Without colour the appearance kernel would be a second position kernel: fold it in.
  if (use_app && rgb) build_lattice(app, xyz, rgb, p.sigma_pos, p.sigma_colour);
  const bool app_pos_only = use_app && !rgb;
  if (app_pos_only) build_lattice(app, xyz, nullptr, p.sigma_pos, 1.0);
  if (use_smooth) build_lattice(smooth, xyz, nullptr, p.sigma_smooth, 1.0);
  std::vector<float> Q = prob, msg_a(n * L), msg_s(n * L);
  for (int it = 0; it < p.iterations; ++it) {
    if (use_app) app.filter_normalized(Q.data(), msg_a.data(), L);
    if (use_smooth) smooth.filter_normalized(Q.data(), msg_s.data(), L);
    for (size_t i = 0; i < n; ++i) {
      // Potts: energy of label l = unary + sum over l' != l of the messages
      //      = unary - message_l + const.
      float e[16];
      float emin = 1e30f;
      for (int l = 0; l < L; ++l) {
        float m = 0;
        if (use_app) m += static_cast<float>(p.w_appearance) * msg_a[i * L + l];
        if (use_smooth) m += static_cast<float>(p.w_smooth) * msg_s[i * L + l];
        e[l] = unary[i * L + l] - m;
        emin = std::min(emin, e[l]);
      }
      float z = 0;
      for (int l = 0; l < L; ++l) {
        e[l] = std::exp(-(e[l] - emin));
        z += e[l];
      }
      for (int l = 0; l < L; ++l) Q[i * L + l] = e[l] / z;
    }
  }
  prob.swap(Q);
}

}  // namespace terraseg
