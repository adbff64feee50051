#include "infer/permutohedral.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "data/core/error.hpp"

namespace terraseg {

namespace {

// Open-addressing hash table of lattice keys (d int16 coordinates; the d+1-th
// is implied because the coordinates of a lattice point sum to zero).
class KeyTable {
 public:
  KeyTable(int d, size_t expected) : d_(d) {
    size_t cap = 64;
    while (cap < expected * 2) cap <<= 1;
    table_.assign(cap, -1);
    keys_.reserve(expected * d);
  }
  size_t size() const { return count_; }
  const int16_t* key(size_t i) const { return &keys_[i * d_]; }
  // Index of key, inserting it when create is true; -1 when absent.
  int32_t find(const int16_t* k, bool create) {
    if (create && (count_ + 1) * 2 > table_.size()) grow();
    size_t h = hash(k) & (table_.size() - 1);
    while (true) {
      int32_t e = table_[h];
      if (e < 0) {
        if (!create) return -1;
        table_[h] = static_cast<int32_t>(count_);
        keys_.insert(keys_.end(), k, k + d_);
        return static_cast<int32_t>(count_++);
      }
      if (std::memcmp(&keys_[size_t(e) * d_], k, sizeof(int16_t) * d_) == 0) return e;
      h = (h + 1) & (table_.size() - 1);
    }
  }

 private:
  size_t hash(const int16_t* k) const {
    size_t h = 0;
    for (int i = 0; i < d_; ++i) {
      h += static_cast<uint16_t>(k[i]);
      h *= 1664525u;
      h ^= h >> 13;
    }
    return h * 2654435761u;
  }
  void grow() {
    std::vector<int32_t> t(table_.size() * 2, -1);
    for (size_t e = 0; e < count_; ++e) {
      size_t h = hash(&keys_[e * d_]) & (t.size() - 1);
      while (t[h] >= 0) h = (h + 1) & (t.size() - 1);
      t[h] = static_cast<int32_t>(e);
    }
    table_.swap(t);
  }
  int d_;
  size_t count_ = 0;
  std::vector<int32_t> table_;
  std::vector<int16_t> keys_;
};

}  // namespace

void PermutohedralLattice::init(const float* f, int d, size_t n) {
  if (d < 1 || d > 16) throw Error("permutohedral lattice", "feature dimension must be in [1, 16]");
  d_ = d;
  n_ = n;
  const int d1 = d + 1;
  offset_.assign(n * d1, 0);
  weight_.assign(n * d1, 0.f);
  // Scale so that the lattice blur matches a unit-variance Gaussian in feature space.
  std::vector<float> scale(d);
  const float inv_std = std::sqrt(2.0f / 3.0f) * d1;
  for (int i = 0; i < d; ++i) scale[i] = inv_std / std::sqrt(float((i + 1) * (i + 2)));
  // canonical[r][i]: coordinate i of the r-th remainder-0 simplex vertex.
  std::vector<int> canonical(d1 * d1);
  for (int r = 0; r <= d; ++r) {
    for (int i = 0; i <= d - r; ++i) canonical[r * d1 + i] = r;
    for (int i = d - r + 1; i <= d; ++i) canonical[r * d1 + i] = r - d1;
  }
  KeyTable table(d, n * d1 / 4 + 16);
  std::vector<float> elevated(d1), bary(d1 + 1);
  std::vector<int> rem0(d1), rank(d1);
  std::vector<int16_t> key(d);
  const float down = 1.0f / d1;
  for (size_t p = 0; p < n; ++p) {
    const float* fp = f + p * d;
    // Elevate into the hyperplane x . 1 = 0 of R^{d+1}.
    float sm = 0;
    for (int j = d; j > 0; --j) {
      const float cf = fp[j - 1] * scale[j - 1];
      elevated[j] = sm - j * cf;
      sm += cf;
    }
    elevated[0] = sm;
    // Nearest remainder-0 lattice point.
    int sum = 0;
    for (int i = 0; i <= d; ++i) {
      const float v = down * elevated[i];
      const float up = std::ceil(v) * d1, dn = std::floor(v) * d1;
      rem0[i] = static_cast<int>((up - elevated[i] < elevated[i] - dn) ? up : dn);
      sum += rem0[i];
    }
    sum /= d1;
    // Rank of each coordinate's remainder (sort order of elevated - rem0).
    std::fill(rank.begin(), rank.end(), 0);
    for (int i = 0; i < d; ++i)
      for (int j = i + 1; j <= d; ++j) {
        if (elevated[i] - rem0[i] < elevated[j] - rem0[j])
          ++rank[i];
        else
          ++rank[j];
      }
    // Bring the point back onto the plane when the rounding left it off.
    for (int i = 0; i <= d; ++i) {
      rank[i] += sum;
      if (rank[i] < 0) {
        rank[i] += d1;
        rem0[i] += d1;
      } else if (rank[i] > d) {
        rank[i] -= d1;
        rem0[i] -= d1;
      }
    }
    // Barycentric coordinates within the simplex.
    std::fill(bary.begin(), bary.end(), 0.f);
    for (int i = 0; i <= d; ++i) {
      const float v = (elevated[i] - rem0[i]) * down;
      bary[d - rank[i]] += v;
      bary[d - rank[i] + 1] -= v;
    }
    bary[0] += 1.0f + bary[d1];
    // The d+1 simplex vertices.
    for (int r = 0; r <= d; ++r) {
      for (int i = 0; i < d; ++i) key[i] = static_cast<int16_t>(rem0[i] + canonical[r * d1 + rank[i]]);
      offset_[p * d1 + r] = table.find(key.data(), true);
      weight_[p * d1 + r] = bary[r];
    }
  }
  m_ = table.size();
  // Neighbours along each lattice direction j: key +/- (1,..,1,-d,1,..,1)-ish steps.
  neighbours_.assign(size_t(d1) * m_ * 2, -1);
  std::vector<int16_t> n1(d), n2(d);
  for (int j = 0; j <= d; ++j)
    for (size_t i = 0; i < m_; ++i) {
      const int16_t* k = table.key(i);
      for (int c = 0; c < d; ++c) {
        n1[c] = static_cast<int16_t>(k[c] - 1);
        n2[c] = static_cast<int16_t>(k[c] + 1);
      }
      if (j < d) {
        n1[j] = static_cast<int16_t>(k[j] + d);
        n2[j] = static_cast<int16_t>(k[j] - d);
      }
      neighbours_[(size_t(j) * m_ + i) * 2] = table.find(n1.data(), false);
      neighbours_[(size_t(j) * m_ + i) * 2 + 1] = table.find(n2.data(), false);
    }
  // Normaliser.
  std::vector<float> ones(n, 1.f);
  norm_.assign(n, 0.f);
  filter(ones.data(), norm_.data(), 1);
}

void PermutohedralLattice::filter(const float* in, float* out, int vd) const {
  const int d1 = d_ + 1;
  // +1 slot for the "missing neighbour" reads being skipped is handled by index checks.
  std::vector<float> val(m_ * vd, 0.f), tmp(m_ * vd, 0.f);
  for (size_t p = 0; p < n_; ++p)
    for (int r = 0; r < d1; ++r) {
      const float w = weight_[p * d1 + r];
      float* v = &val[size_t(offset_[p * d1 + r]) * vd];
      for (int c = 0; c < vd; ++c) v[c] += w * in[p * vd + c];
    }
  for (int j = 0; j < d1; ++j) {
    for (size_t i = 0; i < m_; ++i) {
      const int32_t a = neighbours_[(size_t(j) * m_ + i) * 2], b = neighbours_[(size_t(j) * m_ + i) * 2 + 1];
      const float* vi = &val[i * vd];
      float* t = &tmp[i * vd];
      for (int c = 0; c < vd; ++c) {
        float s = vi[c];
        if (a >= 0) s += 0.5f * val[size_t(a) * vd + c];
        if (b >= 0) s += 0.5f * val[size_t(b) * vd + c];
        t[c] = s;
      }
    }
    val.swap(tmp);
  }
  const float alpha = 1.0f / (1.0f + std::pow(2.0f, -float(d_)));
  for (size_t p = 0; p < n_; ++p) {
    float* o = out + p * vd;
    for (int c = 0; c < vd; ++c) o[c] = 0.f;
    for (int r = 0; r < d1; ++r) {
      const float w = weight_[p * d1 + r] * alpha;
      const float* v = &val[size_t(offset_[p * d1 + r]) * vd];
      for (int c = 0; c < vd; ++c) o[c] += w * v[c];
    }
  }
}

void PermutohedralLattice::filter_normalized(const float* in, float* out, int vd) const {
  filter(in, out, vd);
  for (size_t p = 0; p < n_; ++p) {
    const float z = norm_[p] > 1e-20f ? 1.0f / norm_[p] : 0.f;
    for (int c = 0; c < vd; ++c) out[p * vd + c] *= z;
  }
}

}  // namespace terraseg
