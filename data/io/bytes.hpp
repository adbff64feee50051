// Little-endian loads and stores of LAS/LAZ fields. LAS is little endian; this
// code assumes a little-endian host (x86, ARM).
#pragma once
#include <cstdint>
#include <cstring>

namespace terraseg::bytes {

template <class T>
T ld(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <class T>
void st(uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

}  // namespace terraseg::bytes
