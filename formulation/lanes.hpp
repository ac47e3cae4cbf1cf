#pragma once
// Two lanes of doubles (SSE2, the x86-64 baseline) through GCC's vector extensions, for the
// kernels that treat two entries at once (a 2D block's two rows, two 2D contacts, two
// entries of a long vector), loaded and stored by memcpy (no alignment assumed). Each
// lane does what the scalar code does, so the kernels keep the scalar code's bits.
// Internal: not installed.

#include <cstring>

namespace nscd {

using Lanes = double __attribute__((vector_size(16)));
using LaneMask = long long __attribute__((vector_size(16)));  // a comparison's lanes: all ones or 0

inline Lanes load_lanes(const double* p) {
  Lanes x;
  std::memcpy(&x, p, sizeof x);
  return x;
}
inline void store_lanes(double* p, Lanes x) { std::memcpy(p, &x, sizeof x); }

}  // namespace nscd
