// Pass 2 of inference: per-point results stored on disk, and the output file
// written from the input again with only the classification changed.
//
// LabelStore: one byte per input point (Class, or kIgnore when no tile could
// label it) plus, optionally, three bytes of quantised probabilities
// (ground, building, tree; value / 255), in a memory-mapped temporary file,
// so the per-point state lives in the page cache, not in the heap.
//
// write_labelled():
//   * LAS in -> LAS out without probabilities: the input file is copied byte
//     for byte (header, VLRs, point records, EVLRs) and only the
//     classification field of each record is patched (formats 0-5: the low 5
//     bits of byte 15, flags kept; formats 6-10: byte 16). Every other field
//     is unchanged by construction.
//   * LAZ in and/or out (LAS or LAZ, no probabilities): the same patch on
//     the decoded records, re-encoded when the output ends in .laz
//     (las::transcode): header, VLRs, EVLRs and every other record field kept.
//   * otherwise (PLY, LAS <-> PLY, probabilities requested): the input is
//     streamed through the reader and rewritten by the writer with the
//     classification column set (and prob_ground/prob_building/prob_tree
//     extra dims, u8 with scale 1/255, when asked).
#pragma once
#include <cstdint>
#include <string>

#include "data/core/classes.hpp"

namespace terraseg {

class LabelStore {
 public:
  // Creates "<dir>/labels-<pid>-<n>.bin" of n points (all kIgnore, probs 0).
  LabelStore(const std::string& dir, uint64_t n, bool with_probs);
  ~LabelStore();
  LabelStore(const LabelStore&) = delete;
  LabelStore& operator=(const LabelStore&) = delete;
  uint64_t size() const { return n_; }
  bool with_probs() const { return probs_ != nullptr; }
  // Thread-safe for distinct indices.
  void set(uint64_t i, uint8_t cls) { labels_[i] = cls; }
  void set_probs(uint64_t i, float pg, float pb, float pt);
  uint8_t label(uint64_t i) const { return labels_[i]; }
  const uint8_t* probs(uint64_t i) const { return probs_ + 3 * i; }
  uint64_t count_unlabelled() const;

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t n_ = 0;
  size_t bytes_ = 0;
  uint8_t* base_ = nullptr;
  uint8_t* labels_ = nullptr;
  uint8_t* probs_ = nullptr;
};

// Writes `output` from `input` (same points, same order) with the labels of
// `store` as ASPRS codes (map.out_*). Returns true when the LAS byte-patch
// path was used. Atomic: the output appears only when complete.
bool write_labelled(const std::string& input, const std::string& output, const LabelStore& store,
                    const ClassMap& map);

}  // namespace terraseg
